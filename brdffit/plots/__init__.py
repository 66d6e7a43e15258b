"""Figures: Fresnel curves of real materials, NDF / shadowing curves, BRDF lobes, θh × θd and θh × φh slices.

Every function returns a `matplotlib.figure.Figure` built with the object API (no pyplot state, no backend
chosen: it renders headless and leaves a notebook's backend alone); save it with ``fig.savefig(path,
dpi=fig.dpi)`` (or `save`). The plotted numbers are exactly the model evaluations, so tests read them back
from the artists (``line.get_xydata()``, ``image.get_array()``).

One module per figure: `fresnel`, `ndf`, `lobe`, `slices`; `_style` holds the shared text style, figure
creation, `save` and `luminance`, `_fits` the reading of fits.
"""

from brdffit.plots._style import CHANNELS, DPI, LUMINANCE, STYLE, luminance, new_figure, save  # noqa: F401
from brdffit.plots.fresnel import FRESNEL_MATERIALS, fresnel_curves, fresnel_strip, plot_fresnel  # noqa: F401
from brdffit.plots.lobe import incidence_plane, lobe_values, plot_lobe  # noqa: F401
from brdffit.plots.ndf import matched_ndfs, phong_exponent, plot_ndf  # noqa: F401
from brdffit.plots.slices import (  # noqa: F401
    phi_slice_directions,
    phi_slice_images,
    plot_phi_slice,
    plot_slice,
    slice_directions,
    slice_images,
)
