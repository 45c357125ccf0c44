// The discrete visibility pass of jaxnorm's scanline rasterizer, as an XLA FFI handler (CPU).
//
// For each pixel, the triangle half `q` whose fragment the z-buffer keeps
// (`glDepthFunc(GL_LESS)` in submission order: the smallest window depth wins, ties go to the
// lowest `q`) and that fragment's depth. The same program as the pure-JAX discrete half
// (`jaxnorm.renderer._raster.make_spans`, `make_fragments`, `resolve_depth` and
// `_rasterize._span_point`), with the same floating-point operations in the same order, so that
// both give the same numbers to the bit:
//
//   for each half q, for each row r in [row_start[q], row_start[q] + num_rows[q]):
//     y = float(r) + 0.5, the left and right ends by `edge_point`,
//     columns [max(ceil(clip(x_left, -1, W + 1) - 0.5), 0), min(ceil(clip(x_right, ...)), W)),
//     per column c: t = safe_divide(c + 0.5 - x_left, x_right - x_left),
//                   depth = z_left + t (z_right - z_left), kept when 0 <= depth <= 1.
//
// The two `a + s (b - a)` of that program (an edge point's depth, a fragment's depth) are fused
// multiply-adds exactly where XLA contracts them (its CPU backend does when it optimizes, on a
// processor with FMA): the attribute `fused` says which, the Python wrapper finds it out by
// running the expression through XLA once. This file must be compiled without contraction of
// its own (`-ffp-contract=off`) and without fast-math.
//
// Work is split into bands of `band_rows` image rows; the halves are binned to the bands they
// touch (in increasing q), and each band is resolved by one thread, which walks its halves in
// q order: the result does not depend on the number of threads or on the band height.

#include <algorithm>
#include <atomic>
#include <cfenv>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "arithmetic.h"
#include "xla/ffi/api/ffi.h"

namespace ffi = xla::ffi;

namespace {

using jaxnorm_native::Lerp;
using jaxnorm_native::SafeDivide;

// `jnp.ceil(jnp.clip(x, -1, limit) - 0.5).astype(int32)`: XLA's max and min propagate NaN, and
// its float-to-int conversion takes NaN to 0 (the clipped value is otherwise in range).
template <typename T>
inline int64_t FirstCentreAtOrAfter(T x, T limit) {
  if (std::isnan(x)) return 0;
  T clipped = std::min(std::max(x, T(-1)), limit);
  T value = std::ceil(clipped - T(0.5));
  if (std::isnan(value)) return 0;
  return static_cast<int64_t>(value);
}

struct EdgePoint {
  // Window x and depth at the row centre.
  template <typename T, bool kFused>
  static inline void At(const T* a, const T* b, T y, T* x, T* z) {
    T height = b[1] - a[1];
    T dy = y - a[1];
    *x = a[0] + SafeDivide(dy * (b[0] - a[0]), height);
    T s = SafeDivide(dy, height);
    *z = Lerp<T, kFused>(a[2], s, b[2]);
  }
};

struct Problem {
  int64_t width;
  int64_t height;
  int64_t num_halves;
  int64_t band_rows;
  int64_t num_bands;
  const int32_t* row_start;
  const int32_t* num_rows;
  // Band b's halves are band_halves[band_offset[b] : band_offset[b + 1]], increasing.
  std::vector<int64_t> band_offset;
  std::vector<int32_t> band_halves;
  // What band b counted, written by the thread that resolves it: its spans' fragments
  // (covered pixels before the depth test) and the longest of its spans, as the pure-JAX
  // program's work lists count them.
  int64_t* band_fragments;
  int64_t* band_longest;
};

template <typename T, bool kFused>
inline __attribute__((always_inline)) void ResolveBandImpl(const Problem& problem,
                                                           const T* edges, int64_t band,
                                                           int32_t* out_half, T* out_depth) {
  const int64_t width = problem.width;
  const int64_t q_stride = problem.num_halves;
  const int64_t band_first = band * problem.band_rows;
  const int64_t band_end = std::min(band_first + problem.band_rows, problem.height);
  std::fill(out_half + band_first * width, out_half + band_end * width, -1);
  std::fill(out_depth + band_first * width, out_depth + band_end * width, T(1));
  const T limit = static_cast<T>(width) + T(1);
  int64_t fragments = 0, longest = 0;
  for (int64_t k = problem.band_offset[band]; k < problem.band_offset[band + 1]; ++k) {
    const int32_t q = problem.band_halves[k];
    T corner[12];
    for (int i = 0; i < 12; ++i) corner[i] = edges[i * q_stride + q];
    const int64_t first_row = std::max<int64_t>(problem.row_start[q], band_first);
    const int64_t end_row =
        std::min<int64_t>(int64_t{problem.row_start[q]} + problem.num_rows[q], band_end);
    for (int64_t row = first_row; row < end_row; ++row) {
      const T y = static_cast<T>(static_cast<int32_t>(row)) + T(0.5);
      T x_left, z_left, x_right, z_right;
      EdgePoint::At<T, kFused>(corner, corner + 3, y, &x_left, &z_left);
      EdgePoint::At<T, kFused>(corner + 6, corner + 9, y, &x_right, &z_right);
      const int64_t column_start = std::max<int64_t>(FirstCentreAtOrAfter(x_left, limit), 0);
      const int64_t column_end = std::min<int64_t>(FirstCentreAtOrAfter(x_right, limit), width);
      const T span_width = x_right - x_left;
      const int64_t covered = std::max<int64_t>(column_end - column_start, 0);
      fragments += covered;
      longest = std::max(longest, covered);
      int32_t* half_row = out_half + row * width;
      T* depth_row = out_depth + row * width;
      for (int64_t column = column_start; column < column_end; ++column) {
        const T x = static_cast<T>(static_cast<int32_t>(column)) + T(0.5);
        const T t = SafeDivide(x - x_left, span_width);
        const T depth = Lerp<T, kFused>(z_left, t, z_right);
        if (!(depth >= T(0) && depth <= T(1))) continue;  // NaN fails too
        if (half_row[column] < 0 || depth < depth_row[column]) {
          half_row[column] = q;
          depth_row[column] = depth;
        }
      }
    }
  }
  problem.band_fragments[band] = fragments;
  problem.band_longest[band] = longest;
}

// The band loop, in three builds: separate multiply and add; fused through `std::fma`
// (portable); and, on x86-64 processors with FMA, fused with the FMA instructions inlined (the
// same numbers: an FMA rounds once either way).
template <typename T>
void ResolveBandSeparate(const Problem& problem, const T* edges, int64_t band,
                         int32_t* out_half, T* out_depth) {
  ResolveBandImpl<T, false>(problem, edges, band, out_half, out_depth);
}

template <typename T>
void ResolveBandFused(const Problem& problem, const T* edges, int64_t band, int32_t* out_half,
                      T* out_depth) {
  ResolveBandImpl<T, true>(problem, edges, band, out_half, out_depth);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define JAXNORM_FMA_INSTRUCTIONS 1
template <typename T>
__attribute__((target("fma"))) void ResolveBandFmaInstructions(const Problem& problem,
                                                                const T* edges, int64_t band,
                                                                int32_t* out_half,
                                                                T* out_depth) {
  ResolveBandImpl<T, true>(problem, edges, band, out_half, out_depth);
}
#endif

template <typename T>
using BandFunction = void (*)(const Problem&, const T*, int64_t, int32_t*, T*);

template <typename T>
BandFunction<T> ChooseBandFunction(bool fused) {
  if (!fused) return &ResolveBandSeparate<T>;
#ifdef JAXNORM_FMA_INSTRUCTIONS
  if (__builtin_cpu_supports("fma")) return &ResolveBandFmaInstructions<T>;
#endif
  return &ResolveBandFused<T>;
}

// Shared by the calling thread and the tasks it schedules: bands are claimed one at a time
// from `next`; the caller works too and then waits for the bands others are still on, so it
// never waits for a task that has not started (no deadlock when the pool is busy).
struct Work {
  std::atomic<int64_t> next{0};
  std::mutex mutex;
  std::condition_variable all_done;
  int64_t done = 0;
  int64_t total = 0;
  std::fenv_t environment;
};

template <typename T>
void Drain(const std::shared_ptr<Work>& work, BandFunction<T> resolve_band,
           const Problem& problem, const T* edges, int32_t* out_half, T* out_depth) {
  int64_t finished = 0;
  for (int64_t band; (band = work->next.fetch_add(1)) < work->total;) {
    resolve_band(problem, edges, band, out_half, out_depth);
    ++finished;
  }
  if (finished > 0) {
    std::lock_guard<std::mutex> lock(work->mutex);
    work->done += finished;
    if (work->done == work->total) work->all_done.notify_all();
  }
}

template <typename T>
void Resolve(const Problem& problem, const T* edges, int32_t* out_half, T* out_depth,
             int64_t threads, bool fused, ffi::ThreadPool& pool) {
  const BandFunction<T> resolve_band = ChooseBandFunction<T>(fused);
  auto work = std::make_shared<Work>();
  work->total = problem.num_bands;
  // The tasks run in the caller's floating-point environment (rounding, denormal handling),
  // so that a band gives the same numbers on any thread.
  std::fegetenv(&work->environment);
  const int64_t helpers = std::min(threads, problem.num_bands) - 1;
  // `problem` and the buffers outlive every task that still has a band: the caller waits for
  // all bands below. A task that starts later finds no band and touches only `work`.
  for (int64_t k = 0; k < helpers; ++k) {
    pool.Schedule([work, resolve_band, &problem, edges, out_half, out_depth] {
      if (work->next.load() >= work->total) return;
      std::fenv_t own;
      std::fegetenv(&own);
      std::fesetenv(&work->environment);
      Drain<T>(work, resolve_band, problem, edges, out_half, out_depth);
      std::fesetenv(&own);
    });
  }
  Drain<T>(work, resolve_band, problem, edges, out_half, out_depth);
  std::unique_lock<std::mutex> lock(work->mutex);
  work->all_done.wait(lock, [&] { return work->done == work->total; });
}

ffi::Error Fail(const std::string& message) {
  return ffi::Error(ffi::ErrorCode::kInvalidArgument, "jaxnorm visible_halves: " + message);
}

std::string Shape(ffi::Span<const int64_t> dims) {
  std::string text = "(";
  for (size_t i = 0; i < dims.size(); ++i) {
    text += (i ? ", " : "") + std::to_string(dims[i]);
  }
  return text + (dims.size() == 1 ? ",)" : ")");
}

ffi::Error VisibleHalvesImpl(ffi::ThreadPool pool, ffi::AnyBuffer edges,
                             ffi::Buffer<ffi::S32> row_start, ffi::Buffer<ffi::S32> num_rows,
                             ffi::Result<ffi::Buffer<ffi::S32>> half,
                             ffi::Result<ffi::AnyBuffer> depth,
                             ffi::Result<ffi::Buffer<ffi::S32>> counts, int64_t width,
                             int64_t height, int64_t threads, int64_t band_rows,
                             int64_t fused) {
  const auto dtype = edges.element_type();
  if (dtype != ffi::DataType::F32 && dtype != ffi::DataType::F64) {
    return Fail("edges must be float32 or float64");
  }
  if (depth->element_type() != dtype) {
    return Fail("depth must have the dtype of edges");
  }
  const auto edge_dims = edges.dimensions();
  if (edge_dims.size() != 2 || edge_dims[0] != 12) {
    return Fail("edges must have shape (12, Q); got " + Shape(edge_dims));
  }
  const int64_t num_halves = edge_dims[1];
  if (num_halves > INT32_MAX) return Fail("more than 2^31 - 1 triangle halves");
  if (row_start.dimensions().size() != 1 || row_start.dimensions()[0] != num_halves ||
      num_rows.dimensions().size() != 1 || num_rows.dimensions()[0] != num_halves) {
    return Fail("row_start and num_rows must have shape (Q,) = (" + std::to_string(num_halves) +
                ",); got " + Shape(row_start.dimensions()) + " and " +
                Shape(num_rows.dimensions()));
  }
  if (width < 0 || height < 0 || width > INT32_MAX || height > INT32_MAX) {
    return Fail("width and height must be in [0, 2^31); got " + std::to_string(width) + " x " +
                std::to_string(height));
  }
  const std::vector<int64_t> image = {height, width};
  const auto half_dims = half->dimensions();
  const auto depth_dims = depth->dimensions();
  if (half_dims.size() != 2 || half_dims[0] != height || half_dims[1] != width ||
      depth_dims.size() != 2 || depth_dims[0] != height || depth_dims[1] != width) {
    return Fail("outputs must have shape (height, width) = " +
                Shape(ffi::Span<const int64_t>(image.data(), image.size())));
  }
  if (threads < 0) return Fail("threads must be >= 0 (0: all of XLA's)");
  if (band_rows < 1) return Fail("band_rows must be >= 1");
  if (fused != 0 && fused != 1) return Fail("fused must be 0 or 1");
  if (counts->dimensions().size() != 1 || counts->dimensions()[0] != 2) {
    return Fail("counts must have shape (2,)");
  }
  // [fragments, longest span], as the pure-JAX program counts them (int32).
  int32_t* out_counts = counts->typed_data();
  out_counts[0] = 0;
  out_counts[1] = 0;

  Problem problem;
  problem.width = width;
  problem.height = height;
  problem.num_halves = num_halves;
  problem.band_rows = band_rows;
  problem.num_bands = height == 0 ? 0 : (height - 1) / band_rows + 1;
  problem.row_start = row_start.typed_data();
  problem.num_rows = num_rows.typed_data();
  // Bin the halves to the bands their rows touch, each band's list in increasing q.
  problem.band_offset.assign(problem.num_bands + 1, 0);
  for (int64_t q = 0; q < num_halves; ++q) {
    const int64_t first = problem.row_start[q];
    const int64_t count = problem.num_rows[q];
    if (count == 0) continue;
    if (count < 0 || first < 0 || first + count > height) {
      return Fail("half " + std::to_string(q) + " covers rows [" + std::to_string(first) + ", " +
                  std::to_string(first + count) + "), outside the image's rows [0, " +
                  std::to_string(height) + ")");
    }
    for (int64_t b = first / band_rows; b <= (first + count - 1) / band_rows; ++b) {
      ++problem.band_offset[b + 1];
    }
  }
  for (int64_t b = 0; b < problem.num_bands; ++b) {
    problem.band_offset[b + 1] += problem.band_offset[b];
  }
  problem.band_halves.resize(problem.band_offset[problem.num_bands]);
  {
    std::vector<int64_t> fill(problem.band_offset.begin(), problem.band_offset.end() - 1);
    for (int64_t q = 0; q < num_halves; ++q) {
      const int64_t first = problem.row_start[q];
      const int64_t count = problem.num_rows[q];
      if (count == 0) continue;
      for (int64_t b = first / band_rows; b <= (first + count - 1) / band_rows; ++b) {
        problem.band_halves[fill[b]++] = static_cast<int32_t>(q);
      }
    }
  }
  if (problem.num_bands == 0 || width == 0) return ffi::Error::Success();
  std::vector<int64_t> band_fragments(problem.num_bands), band_longest(problem.num_bands);
  problem.band_fragments = band_fragments.data();
  problem.band_longest = band_longest.data();

  if (threads == 0) threads = std::max<int64_t>(pool.num_threads(), 1);
  int32_t* out_half = half->typed_data();
  if (dtype == ffi::DataType::F32) {
    Resolve<float>(problem, reinterpret_cast<const float*>(edges.untyped_data()), out_half,
                   reinterpret_cast<float*>(depth->untyped_data()), threads, fused != 0, pool);
  } else {
    Resolve<double>(problem, reinterpret_cast<const double*>(edges.untyped_data()), out_half,
                    reinterpret_cast<double*>(depth->untyped_data()), threads, fused != 0,
                    pool);
  }
  int64_t fragments = 0, longest = 0;
  for (int64_t b = 0; b < problem.num_bands; ++b) {
    fragments += band_fragments[b];
    longest = std::max(longest, band_longest[b]);
  }
  out_counts[0] = static_cast<int32_t>(std::min<int64_t>(fragments, INT32_MAX));
  out_counts[1] = static_cast<int32_t>(longest);
  return ffi::Error::Success();
}

}  // namespace

// The one exported symbol (the library is built with hidden visibility).
extern "C" __attribute__((visibility("default"))) XLA_FFI_Error* JaxnormVisibleHalves(
    XLA_FFI_CallFrame* call_frame);

XLA_FFI_DEFINE_HANDLER_SYMBOL(JaxnormVisibleHalves, VisibleHalvesImpl,
                              ffi::Ffi::Bind()
                                  .Ctx<ffi::ThreadPool>()
                                  .Arg<ffi::AnyBuffer>()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Ret<ffi::Buffer<ffi::S32>>()
                                  .Ret<ffi::AnyBuffer>()
                                  .Ret<ffi::Buffer<ffi::S32>>()
                                  .Attr<int64_t>("width")
                                  .Attr<int64_t>("height")
                                  .Attr<int64_t>("threads")
                                  .Attr<int64_t>("band_rows")
                                  .Attr<int64_t>("fused"));
