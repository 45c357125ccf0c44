"""fitting: minimax (Remez) and Chebyshev polynomial fitting of scalar JAX functions, rigorous
error bounds, coefficient quantisation, and the paper's claims C5-C6.

Independent of `jaxnorm`: it fits any scalar JAX-traceable function.
"""

from ._polynomial import horner as horner
