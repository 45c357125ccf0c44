// The discrete half of `SilhouetteWalk` antialiasing, as an XLA FFI handler (CPU).
//
// Walks every silhouette edge across the pixel grid (one crossing per row or column centre
// line it spans), collects the crossings in the image and sorts them by pair (nearest first,
// ties in walking order). For each pair it keeps the nearest crossing that forms the outline
// (the outer pixel shows the background or something no nearer than the edge there) and the
// nearest later crossing that bounds with it a part or a gap narrower than the pixel spacing
// (`SecondKind`). Returns the kept crossings that blend (the pair lies on the edge's own
// axis), in pair order, a pair's outline first: the same list as the pure-JAX walk of
// `jaxnorm.renderer._antialias` (`_walk_pairs`), computed with the same floating-point
// operations in the same order, so that both give the same pairs.
//
// The crossing work list is per silhouette edge entry (`first`, `count`: computed in JAX,
// O(faces)); a pair is `2 p + rows` for the lower-index pixel `p` of the pair, `rows` = 1 for
// a horizontal pair (crossed along a row centre line) and 0 for a vertical one, so outputs
// have the static size `4 H W` (two slots per pair). `a + s (b - a)` is a fused multiply-add
// exactly where XLA contracts it (the attribute `fused`, as for the visibility pass). Compile
// with `-ffp-contract=off`, without fast-math.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "arithmetic.h"
#include "xla/ffi/api/ffi.h"

namespace ffi = xla::ffi;

namespace {

using jaxnorm_native::Lerp;
using jaxnorm_native::SafeDivide;

// `jnp.floor(x).astype(int32)` for a finite `x` (the caller checks finiteness).
template <typename T>
inline int64_t FloorToInt(T x) {
  T value = std::floor(x);
  if (value < T(INT32_MIN)) return INT32_MIN;
  if (value > T(INT32_MAX)) return INT32_MAX;
  return static_cast<int64_t>(value);
}

// One crossing of an edge entry with a centre line, as both passes see it.
template <typename T>
struct Crossing {
  int64_t pair;
  int32_t entry;
  int32_t start, end;  // the edge's vertices
  int64_t serial;      // place in walking order (the pure-JAX work list's index)
  T position;          // across the line (pixels)
  T depth;             // the edge's window depth there
  T outer_depth;       // the outer pixel's depth (infinity: background)
  bool inner_high;
  bool outline;
};

constexpr int32_t kPart = 1;  // SilhouettePairs.kind
constexpr int32_t kGap = 2;

// Every crossing of the silhouette edge entries with the centre lines, in walking order,
// each one in the image given to `visit`. Returns the number of crossings walked.
template <typename T, bool kFused, typename Visit>
int64_t Walk(int64_t width, int64_t height, int64_t num_edges, const T* x, const T* y,
             const T* vertex_depth, const int32_t* start, const int32_t* end, const int32_t* own,
             const int32_t* first, const int32_t* count, const int32_t* triangle,
             const T* pixel_depth, Visit&& visit) {
  const T tolerance = T(8) * std::numeric_limits<T>::epsilon();
  int64_t serial = 0;
  for (int64_t e = 0; e < 2 * num_edges; ++e) {
    const int64_t n = count[e];
    if (n <= 0) continue;
    const bool rows = e < num_edges;
    const int64_t edge = rows ? e : e - num_edges;
    const int32_t a = start[edge], b = end[edge], k = own[edge];
    const T along0 = rows ? y[a] : x[a];
    const T along1 = rows ? y[b] : x[b];
    const T across0 = rows ? x[a] : y[a];
    const T across1 = rows ? x[b] : y[b];
    const T own_along = rows ? y[k] : x[k];
    const T own_across = rows ? x[k] : y[k];
    const T u_own = SafeDivide(own_along - along0, along1 - along0);
    const bool inner_high = own_across > Lerp<T, kFused>(across0, u_own, across1);
    const int64_t extent = rows ? width : height;
    for (int64_t local = 0; local < n; ++local, ++serial) {
      const int64_t line = int64_t{first[e]} + local;
      const T centre = static_cast<T>(static_cast<int32_t>(line)) + T(0.5);
      const T u = SafeDivide(centre - along0, along1 - along0);
      const T crossing = Lerp<T, kFused>(across0, u, across1);
      if (!std::isfinite(crossing)) continue;
      const int64_t low = FloorToInt(crossing - T(0.5));
      if (low < 0 || low + 1 >= extent) continue;
      const int64_t inner_index = low + (inner_high ? 1 : 0);
      const int64_t outer_index = low + 1 - (inner_high ? 1 : 0);
      const int64_t inner = rows ? line * width + inner_index : inner_index * width + line;
      const int64_t outer = rows ? line * width + outer_index : outer_index * width + line;
      Crossing<T> c;
      c.depth = Lerp<T, kFused>(vertex_depth[a], u, vertex_depth[b]);
      c.outer_depth =
          triangle[outer] < 0 ? std::numeric_limits<T>::infinity() : pixel_depth[outer];
      c.outline = c.outer_depth >= c.depth - tolerance;
      c.pair = 2 * std::min(inner, outer) + (rows ? 1 : 0);
      c.entry = static_cast<int32_t>(e);
      c.start = a;
      c.end = b;
      c.serial = serial;
      c.position = crossing;
      c.inner_high = inner_high;
      visit(c);
    }
  }
  return serial;
}

// `_second_crossing` of `jaxnorm.renderer._antialias`: whether `other` bounds, with the
// pair's outline crossing `near`, a part (inward faces) or a gap (outward faces) narrower
// than the pixel spacing; the kind, or 0.
template <typename T>
int32_t SecondKind(const Crossing<T>& near, const Crossing<T>& other) {
  const T tolerance = T(8) * std::numeric_limits<T>::epsilon();
  const bool distinct = (other.start != near.start || other.end != near.end) &&
                        other.position != near.position;
  if (!distinct) return 0;
  const bool near_towards = near.inner_high == (other.position > near.position);
  const bool towards = other.inner_high == (near.position > other.position);
  if (near_towards && towards && other.outline) return kPart;
  const bool gap = !near_towards && !towards && other.depth >= near.depth &&
                   other.outer_depth >= near.depth - (other.depth - near.depth) - tolerance;
  return gap ? kGap : 0;
}

// `a` comes first in a pair's order (nearest, then walking order).
template <typename T>
bool Before(const Crossing<T>& a, const Crossing<T>& b) {
  return a.depth < b.depth || (a.depth == b.depth && a.serial < b.serial);
}

ffi::Error Fail(const std::string& message) {
  return ffi::Error(ffi::ErrorCode::kInvalidArgument, "jaxnorm silhouette_pairs: " + message);
}

bool IsVector(ffi::Span<const int64_t> dims, int64_t size) {
  return dims.size() == 1 && dims[0] == size;
}

template <typename T>
ffi::Error Run(int64_t width, int64_t height, int64_t fused, ffi::AnyBuffer window,
               ffi::Buffer<ffi::S32> edges, ffi::Buffer<ffi::S32> lines,
               ffi::Buffer<ffi::S32> triangle, ffi::AnyBuffer depth, int32_t* out_pair,
               int32_t* out_entry, int32_t* out_flags, int32_t* out_counts) {
  const int64_t num_vertices = window.dimensions()[1];
  const int64_t num_edges = edges.dimensions()[1];
  const T* w = reinterpret_cast<const T*>(window.untyped_data());
  const T *x = w, *y = w + num_vertices, *vertex_depth = w + 2 * num_vertices;
  const int32_t* e = edges.typed_data();
  const int32_t *start = e, *end = e + num_edges, *own = e + 2 * num_edges;
  for (int64_t k = 0; k < 3 * num_edges; ++k) {
    if (e[k] < 0 || e[k] >= num_vertices) {
      return Fail("edge vertex " + std::to_string(e[k]) + " outside [0, " +
                  std::to_string(num_vertices) + ")");
    }
  }
  const int32_t* l = lines.typed_data();
  const int32_t *first = l, *count = l + 2 * num_edges;
  for (int64_t k = 0; k < 2 * num_edges; ++k) {
    const int64_t extent = k < num_edges ? height : width;
    if (count[k] > 0 && (first[k] < 0 || int64_t{first[k]} + count[k] > extent)) {
      return Fail("edge entry " + std::to_string(k) + " crosses lines outside the image");
    }
  }
  const T* pixel_depth = reinterpret_cast<const T*>(depth.untyped_data());
  const int32_t* visible = triangle.typed_data();
  // Every crossing in the image (a few per outline pixel), then each pair's in order.
  std::vector<Crossing<T>> found;
  auto collect = [&](const Crossing<T>& c) { found.push_back(c); };
  const int64_t crossings =
      fused ? Walk<T, true>(width, height, num_edges, x, y, vertex_depth, start, end, own, first,
                            count, visible, pixel_depth, collect)
            : Walk<T, false>(width, height, num_edges, x, y, vertex_depth, start, end, own,
                             first, count, visible, pixel_depth, collect);
  std::sort(found.begin(), found.end(), [](const Crossing<T>& a, const Crossing<T>& b) {
    return a.pair < b.pair || (a.pair == b.pair && Before(a, b));
  });
  // The kept crossings that blend (their own axis: rows for an edge more vertical than
  // horizontal), in pair order, a pair's outline first.
  auto blends = [&](const Crossing<T>& c) {
    const bool rows = c.entry < num_edges;
    const T dx = x[c.end] - x[c.start];
    const T dy = y[c.end] - y[c.start];
    return rows == (std::abs(dy) >= std::abs(dx));
  };
  int64_t kept = 0;
  auto emit = [&](const Crossing<T>& c, int32_t kind) {
    out_pair[kept] = static_cast<int32_t>(c.pair);
    out_entry[kept] = c.entry;
    out_flags[kept] = (c.inner_high ? 1 : 0) + 2 * kind;
    ++kept;
  };
  // Per pair: its outline, the nearest outline crossing; then the nearest later crossing
  // that bounds a part or gap with it.
  for (size_t run = 0; run < found.size();) {
    size_t stop = run;
    while (stop < found.size() && found[stop].pair == found[run].pair) ++stop;
    size_t near = run;
    while (near < stop && !found[near].outline) ++near;
    if (near < stop) {
      int32_t kind = 0;
      size_t other = near + 1;
      for (; other < stop; ++other) {
        kind = SecondKind(found[near], found[other]);
        if (kind != 0) break;
      }
      if (blends(found[near])) emit(found[near], kind);
      if (kind != 0 && blends(found[other])) emit(found[other], kind);
    }
    run = stop;
  }
  // The slots from `kept` on are left as they are: the caller reads the first `kept`
  // (`_pairs_of_slots` masks the others). Filling them wrote 12 bytes for each of the
  // 4 H W slots, most of the kernel's time at 512^2 and above.
  out_counts[0] = static_cast<int32_t>(kept);
  out_counts[1] = static_cast<int32_t>(std::min<int64_t>(crossings, INT32_MAX));
  return ffi::Error::Success();
}

ffi::Error SilhouettePairsImpl(ffi::AnyBuffer window, ffi::Buffer<ffi::S32> edges,
                               ffi::Buffer<ffi::S32> lines, ffi::Buffer<ffi::S32> triangle,
                               ffi::AnyBuffer depth, ffi::Result<ffi::Buffer<ffi::S32>> pair,
                               ffi::Result<ffi::Buffer<ffi::S32>> entry,
                               ffi::Result<ffi::Buffer<ffi::S32>> flags,
                               ffi::Result<ffi::Buffer<ffi::S32>> counts, int64_t width,
                               int64_t height, int64_t fused) {
  const auto dtype = window.element_type();
  if (dtype != ffi::DataType::F32 && dtype != ffi::DataType::F64) {
    return Fail("window must be float32 or float64");
  }
  if (depth.element_type() != dtype) return Fail("depth must have the dtype of window");
  if (width < 1 || height < 1 || width > INT32_MAX / 4 / height) {
    return Fail("bad image size " + std::to_string(width) + " x " + std::to_string(height));
  }
  if (window.dimensions().size() != 2 || window.dimensions()[0] != 3) {
    return Fail("window must have shape (3, V)");
  }
  if (edges.dimensions().size() != 2 || edges.dimensions()[0] != 3) {
    return Fail("edges must have shape (3, E)");
  }
  const int64_t num_edges = edges.dimensions()[1];
  if (lines.dimensions().size() != 2 || lines.dimensions()[0] != 2 ||
      lines.dimensions()[1] != 2 * num_edges) {
    return Fail("lines must have shape (2, 2 E)");
  }
  const auto image = triangle.dimensions();
  if (image.size() != 2 || image[0] != height || image[1] != width ||
      depth.dimensions().size() != 2 || depth.dimensions()[0] != height ||
      depth.dimensions()[1] != width) {
    return Fail("triangle and depth must have shape (height, width)");
  }
  const int64_t num_slots = 4 * width * height;
  if (!IsVector(pair->dimensions(), num_slots) || !IsVector(entry->dimensions(), num_slots) ||
      !IsVector(flags->dimensions(), num_slots) || !IsVector(counts->dimensions(), 2)) {
    return Fail("outputs must have shapes (4 H W,) x 3 and (2,)");
  }
  if (fused != 0 && fused != 1) return Fail("fused must be 0 or 1");
  if (dtype == ffi::DataType::F32) {
    return Run<float>(width, height, fused, window, edges, lines, triangle, depth,
                      pair->typed_data(), entry->typed_data(), flags->typed_data(),
                      counts->typed_data());
  }
  return Run<double>(width, height, fused, window, edges, lines, triangle, depth,
                     pair->typed_data(), entry->typed_data(), flags->typed_data(),
                     counts->typed_data());
}

}  // namespace

extern "C" __attribute__((visibility("default"))) XLA_FFI_Error* JaxnormSilhouettePairs(
    XLA_FFI_CallFrame* call_frame);

XLA_FFI_DEFINE_HANDLER_SYMBOL(JaxnormSilhouettePairs, SilhouettePairsImpl,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::AnyBuffer>()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Arg<ffi::AnyBuffer>()
                                  .Ret<ffi::Buffer<ffi::S32>>()
                                  .Ret<ffi::Buffer<ffi::S32>>()
                                  .Ret<ffi::Buffer<ffi::S32>>()
                                  .Ret<ffi::Buffer<ffi::S32>>()
                                  .Attr<int64_t>("width")
                                  .Attr<int64_t>("height")
                                  .Attr<int64_t>("fused"));
