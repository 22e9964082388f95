"""boresight: alignment of aircraft electro-optical cameras to the AHRS with RTK GPS.

The method is that of Opromolla et al. / CIRA (Sensors 2010, "Boresighting of airborne EO sensors
with CDGPS and AHRS"): target lines of sight measured in each camera image and, independently, from
RTK GPS positions and static AHRS attitude; Davenport's q-method gives each camera's rotation.
Conventions (frames, units, matrix names) are in docs/architecture.md.

``q_method`` is imported on first use (PEP 562), so that ``import boresight`` and ``boresight --help`` do not
pay for numpy.
"""

__version__ = "0.1.0"
__all__ = ["q_method", "__version__"]


def __getattr__(name):
    if name == "q_method":
        from .estimate.qmethod import q_method
        return q_method
    raise AttributeError(f"module 'boresight' has no attribute {name!r}")
