"""jaxnorm.testing: assertions for your own tests, in the spirit of `numpy.testing`.

- `assert_unit_normals`: finite, unit length (optionally allowing exact zero vectors).
- `assert_close_to_slerp`: a span method within an angle of SLERP over a range of psi;
  `compare_to_slerp` measures without asserting (`jaxnorm.paper`'s accuracy table uses it);
  `angle_degrees` is the angle metric, `end_normals_at` the end normals of its sweep.
- `assert_finite_gradients`: no NaN or inf in the value, forward or reverse mode.
- `check_render_gradients`: gradients of a scalar loss (of `render`) against central
  finite differences.
- `assert_error_bound` (from `fitting.testing`): a polynomial within an error bound on an
  interval, sampled, certified or exhaustively in a floating format.

`jaxnorm.testing.strategies` holds hypothesis strategies (needs `hypothesis`); the pytest
plugin (fixtures, `pytest --jaxnorm-claims`) is registered when jaxnorm is installed. Neither
pytest nor hypothesis is imported by `import jaxnorm` or `import jaxnorm.testing`.
"""

from fitting.testing import ErrorBoundCheck as ErrorBoundCheck
from fitting.testing import assert_error_bound as assert_error_bound

from ._gradients import DirectionalDerivative as DirectionalDerivative
from ._gradients import FiniteGradients as FiniteGradients
from ._gradients import GradientCheck as GradientCheck
from ._gradients import assert_finite_gradients as assert_finite_gradients
from ._gradients import check_render_gradients as check_render_gradients
from ._normals import SlerpComparison as SlerpComparison
from ._normals import angle_degrees as angle_degrees
from ._normals import assert_close_to_slerp as assert_close_to_slerp
from ._normals import assert_unit_normals as assert_unit_normals
from ._normals import compare_to_slerp as compare_to_slerp
from ._normals import end_normals_at as end_normals_at
from ._normals import reference_slerp as reference_slerp
from ._scenes import BUILTIN_MESH_SPECS as BUILTIN_MESH_SPECS
from ._scenes import framing_camera as framing_camera
from ._scenes import parallax_slit as parallax_slit
from ._scenes import spiked_sphere as spiked_sphere
from ._silhouettes import Motion as Motion
from ._silhouettes import SilhouetteGradientCheck as SilhouetteGradientCheck
from ._silhouettes import pixel_length as pixel_length
from ._silhouettes import ramp_weights as ramp_weights
from ._silhouettes import silhouette_gradient_ratios as silhouette_gradient_ratios
from ._silhouettes import translated_vertices as translated_vertices
