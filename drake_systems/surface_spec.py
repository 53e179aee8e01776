"""A work piece as a scenario names it (``--surface``), parsed without Drake: the
scenario checks it before anything is built, and `hcvae-run --help` stays quick.
`drake_systems.surfaces` makes the surface itself."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

SURFACE_KINDS = ("plate", "tilted", "cylinder", "mesh")
MAX_TILT_DEG = 80.0


class SurfaceError(ValueError):
    """A surface that cannot be used: unknown kind, bad value, unreadable mesh."""


@dataclass(frozen=True)
class SurfaceSpec:
    """A parsed ``--surface``: its kind and its value (degrees, metres or a path)."""

    kind: str
    value: float | str | None = None

    @classmethod
    def parse(cls, spec: str) -> SurfaceSpec:
        """Raises SurfaceError: an unknown kind, a bad or missing value."""
        kind, sep, text = spec.strip().partition(":")
        if kind not in SURFACE_KINDS:
            raise SurfaceError(
                f"{spec!r}: unknown surface kind {kind!r}; expected plate, "
                "tilted:DEG, cylinder:RADIUS_M or mesh:PATH.obj"
            )
        if kind == "plate":
            if sep:
                raise SurfaceError(f"{spec!r}: plate takes no value")
            return cls("plate")
        if not text:
            raise SurfaceError(f"{spec!r}: {kind} needs a value after ':'")
        if kind == "mesh":
            path = Path(text).expanduser()
            if path.suffix.lower() != ".obj":
                raise SurfaceError(f"{spec!r}: a mesh work piece is an .obj file")
            if not path.is_file():
                raise SurfaceError(f"{spec!r}: no such file {path}")
            return cls("mesh", str(path))
        try:
            value = float(text)
        except ValueError:
            raise SurfaceError(f"{spec!r}: {text!r} is not a number") from None
        if kind == "tilted" and not (math.isfinite(value) and abs(value) <= MAX_TILT_DEG):
            raise SurfaceError(f"{spec!r}: the tilt must be within +-{MAX_TILT_DEG:g} degrees")
        if kind == "cylinder" and not (math.isfinite(value) and value > 0):
            raise SurfaceError(f"{spec!r}: the radius must be positive, got {text}")
        return cls(kind, value)

    @property
    def label(self) -> str:
        if self.value is None:
            return self.kind
        if isinstance(self.value, str):
            return f"{self.kind}:{self.value}"
        return f"{self.kind}:{self.value:g}"
