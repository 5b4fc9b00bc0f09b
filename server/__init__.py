"""europa-nav: autonomy stack and operator console for a wheel-on-limb rover."""

__version__ = "0.1.0"
