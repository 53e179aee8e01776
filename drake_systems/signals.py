"""The station's vector signals, named: each layout is defined here once, and every
producer, consumer and test reads it through these names.

Each layout is a `namedview` over a plain vector, so a port's value reads
``Command(value).fz``, and a logged array's column reads ``log[:, index(Command, "fz")]``
(`index` and `span` below).
"""

from __future__ import annotations

from pydrake.common.containers import namedview

from hcvae.strokes import STROKE_POINT_FIELDS

# The tip command that TouchTrajectorySource emits and the controller follows: position,
# velocity and acceleration of the tip in the world frame [m, m/s, m/s^2], the force
# reference along the surface normal [N] (pressing positive), the point's surface
# coordinates (u, v) [m] (`drake_systems.surfaces`), the surface frame there in the
# world (its u tangent t and outward normal n) and its angular velocity and acceleration
# as the tip moves along the surface [rad/s, rad/s^2], the index of the line being drawn (a row
# of the stroke points; -1 while the tool is up), and the index of the text's character
# being drawn (-1 between characters).
Command = namedview(
    "Command",
    ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "fz", "u", "v")
    + ("tx", "ty", "tz", "nx", "ny", "nz", "wx", "wy", "wz", "alx", "aly", "alz")
    + ("stroke", "glyph"),
)

# A letter's line, one row of its stroke points (StrokeOrderSource's output): its start
# and end on the work piece [m] and the normal force there [N] (`hcvae.strokes`)
StrokePoint = namedview("StrokePoint", STROKE_POINT_FIELDS)

# The wrench the wrist sensor measures (WristForceSensor's output): what the flange applies
# to the tool, at and in the sensor frame, torque then force, as a SpatialForce's
# coefficients [N m, N]
Wrench = namedview("Wrench", ("tx", "ty", "tz", "fx", "fy", "fz"))

# The tool's contact with the work piece that ContactForceReader sums from the plant's
# contact results: the force on the tool in the world frame [N], the area-weighted patch
# centroid in the world frame [m], the total patch area [m^2], and how many hydroelastic
# and point contacts make it up.
Contact = namedview(
    "Contact",
    ("fx", "fy", "fz", "cx", "cy", "cz", "area", "num_hydroelastic", "num_point"),
)

# The mark one contact sample leaves (hcvae_app.marks.MarkModel): the patch centre in the
# surface's coordinates (u, v) [m], its radius [m], and the amount (ink: 1 or 0; wear: removed depth [m]).
Mark = namedview("Mark", ("x", "y", "radius", "amount"))


def index(view, name: str) -> int:
    """The position of field `name` in the layout `view`."""
    return view.get_fields().index(name)


def span(view, first: str, last: str) -> slice:
    """The slice of the layout `view` from field `first` to field `last`, inclusive."""
    return slice(index(view, first), index(view, last) + 1)


def size(view) -> int:
    """The number of entries in the layout `view`."""
    return len(view.get_fields())
