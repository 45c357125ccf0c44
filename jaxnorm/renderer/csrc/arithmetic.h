// The floating-point operations the native kernels share with the pure-JAX programs they
// repeat: each written as XLA computes it, so that both give the same numbers to the bit.
#ifndef JAXNORM_RENDERER_CSRC_ARITHMETIC_H_
#define JAXNORM_RENDERER_CSRC_ARITHMETIC_H_

#include <cmath>

namespace jaxnorm_native {

// `jaxnorm._numerics.safe_divide`: `a / b` where `b != 0`, else 0.
template <typename T>
inline T SafeDivide(T a, T b) {
  return b != T(0) ? a / b : T(0);
}

// `a + s (b - a)`, fused into one multiply-add exactly where XLA contracts it (`kFused`).
template <typename T, bool kFused>
inline T Lerp(T a, T s, T b) {
  if constexpr (kFused) {
    return std::fma(s, b - a, a);
  } else {
    return a + s * (b - a);
  }
}

}  // namespace jaxnorm_native

#endif  // JAXNORM_RENDERER_CSRC_ARITHMETIC_H_
