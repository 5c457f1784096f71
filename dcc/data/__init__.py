"""Synthetic volumes (Möbius strip, analytic fixtures), NRRD writing and PNG output.

Entry points: :func:`synth.mobius`, :func:`synth.sphere`, :func:`synth.torus`,
:func:`synth.polynomial`, :func:`synth.write_nrrd`, :func:`png.rgba_nrrd_to_png`,
:func:`png.gray_to_png`; command line ``python -m dcc.data``.
"""

from .png import gray_to_png, rgba_nrrd_to_png
from .synth import MOBIUS_CAMERA, Volume, mobius, polynomial, sphere, torus, write_nrrd

__all__ = [
    "MOBIUS_CAMERA",
    "Volume",
    "gray_to_png",
    "mobius",
    "polynomial",
    "rgba_nrrd_to_png",
    "sphere",
    "torus",
    "write_nrrd",
]
