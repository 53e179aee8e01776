"""A run's Meshcat replay (``replay.html``): the station's recording, framed on the work,
with the mark growing on the surface as the replay's time goes, the normal contact force
as an arrow at the tip, and the commanded path as a faint line.

The mark is the run's own (`RunResult.marks`, the same samples as ``plate.png``), laid
on the work piece along its normal through the surface's own map (plate, tilted plate,
cylinder or mesh alike), in pieces of `PIECE_S` of the run, each shown from its time on
by the recording's animation. The pieces are decimated to `SPACING_M` along the path,
which keeps a long text's replay small.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat, Rgba
from pydrake.math import RigidTransform, RotationMatrix

from drake_systems.signals import Command, Contact, Mark, index, span
from hcvae_common.runs import spaced, true_runs

_X, _Y, _RADIUS, _AMOUNT = (index(Mark, f) for f in ("x", "y", "radius", "amount"))
_POSITION = span(Command, "x", "z")

ROOT = "/replay"  # the scene-tree folder of everything the replay adds
PIECE_S = 0.25  # the mark is shown in pieces of this much of the run [s] ...
MAX_PIECES = 400  # ... or longer ones, so that a long run has at most this many
SPACING_M = 3e-4  # the mark's samples kept this far apart along the path [m]
LIFT_M = 2e-4  # the mark lies this far above the surface, so that it is not hidden in it
MIN_HALF_WIDTH_M = 2.5e-4  # the narrowest mark drawn (half its width) [m]
FORCE_ARROW_M_PER_N = 0.01  # the force arrow's length per newton [m]
FORCE_ARROW_OFFSET_M = 0.008  # the arrow stands this far from the tip [m]
FORCE_SHOWN_N = 0.01  # the arrow shows while the normal force is over this [N]
INK_RGB = (0.02, 0.03, 0.2)
# the grinder's mark, from lightly to deeply ground
WEAR_RGB = ((0.85, 0.62, 0.35), (0.35, 0.12, 0.05))
PATH_RGBA = Rgba(0.15, 0.45, 0.95, 0.35)
FORCE_RGBA = Rgba(0.9, 0.15, 0.1, 1.0)
# The camera: a narrower view than Meshcat's default 75 degrees, from farther away, so
# that the tool above the mark does not loom over it
FIELD_OF_VIEW_DEG = 30.0
FRAME_FILL = 0.85  # the mark's radius as a share of the view's half height
ELEVATION_DEG = 60.0  # the camera above the work piece's plane


@dataclass(frozen=True)
class MarkPiece:
    """A piece of the mark, shown from time `t` on: a triangle mesh in the world frame."""

    t: float
    vertices: np.ndarray  # (3, N)
    faces: np.ndarray  # (3, M) int32
    colors: np.ndarray  # (3, N) RGB in [0, 1]


def _ribbon(uv: np.ndarray, half_width: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two edges (K, 2) each of a strip of `half_width` (K) about the path `uv`
    (K, 2), in the surface's coordinates; a single sample gives a small square."""
    if len(uv) == 1:
        d = np.array([[1.0, 0.0]])
        uv = np.vstack([uv - half_width[:, None] * d, uv + half_width[:, None] * d])
        half_width = np.repeat(half_width, 2)
    tangent = np.gradient(uv, axis=0)
    norm = np.linalg.norm(tangent, axis=1, keepdims=True)
    tangent = np.where(norm > 0, tangent / np.where(norm > 0, norm, 1.0), [1.0, 0.0])
    side = np.c_[-tangent[:, 1], tangent[:, 0]] * half_width[:, None]
    return uv + side, uv - side


def mark_pieces(
    marks: np.ndarray,
    t: np.ndarray,
    surface,
    mode: str,
    *,
    piece_s: float = PIECE_S,
    spacing_m: float = SPACING_M,
    lift_m: float = LIFT_M,
) -> list[MarkPiece]:
    """The mark of a run's samples `marks` (K, `signals.Mark`, at times `t`) on
    `surface`, as `MarkPiece`s of `piece_s` (longer if there would be more than
    `MAX_PIECES`). Ink is one colour; wear is coloured by how much each sample removed,
    against the run's 95th percentile."""
    if len(marks) == 0:
        return []
    duration = float(t[-1] - t[0])
    piece_s = max(piece_s, duration / MAX_PIECES)
    on = marks[:, _AMOUNT] > 0
    positive = marks[on, _AMOUNT]
    scale = float(np.percentile(positive, 95)) if mode == "wear" and len(positive) else 1.0
    bins = np.floor((t - t[0]) / piece_s).astype(int)
    pieces = []
    for b in np.unique(bins[on]):
        vertices, faces, colors, n = [], [], [], 0
        in_bin = on & (bins == b)
        for start, end in true_runs(in_bin):
            # a piece's stroke starts where the previous piece's ended: no gap between
            lo = start - 1 if start > 0 and on[start - 1] else start
            rows = np.arange(lo, end)
            uv = marks[rows][:, [_X, _Y]]
            keep = rows[spaced(uv, spacing_m)]
            uv = marks[keep][:, [_X, _Y]]
            half = np.maximum(marks[keep, _RADIUS], MIN_HALF_WIDTH_M)
            left, right = _ribbon(uv, half)
            m = len(left)
            edge = np.vstack([left, right])
            vertices.append(surface.point(edge, lift_m))
            k = np.arange(m - 1)
            faces.append(np.c_[n + k, n + k + 1, n + m + k])
            faces.append(np.c_[n + k + 1, n + m + k + 1, n + m + k])
            if mode == "wear":
                depth = np.clip(marks[keep, _AMOUNT] / scale, 0.0, 1.0)
                if len(keep) < m:  # the single sample's square
                    depth = np.repeat(depth, 2)
                shade = np.outer(1 - depth, WEAR_RGB[0]) + np.outer(depth, WEAR_RGB[1])
                colors.append(np.vstack([shade, shade]))
            else:
                colors.append(np.tile(INK_RGB, (2 * m, 1)))
            n += 2 * m
        pieces.append(
            MarkPiece(
                t=float(t[0] + b * piece_s),
                vertices=np.ascontiguousarray(np.vstack(vertices).T),
                faces=np.ascontiguousarray(np.vstack(faces).T, dtype=np.int32),
                colors=np.ascontiguousarray(np.vstack(colors).T),
            )
        )
    return pieces


def camera_pose(surface, points_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(camera, target) in the world frame: looking at the centre of `points_W` (K, 3),
    the mark or the commanded drawing, from the work piece's -v side (so that the text
    reads upright), `ELEVATION_DEG` above its plane, near enough that the points fill
    `FRAME_FILL` of the view's half height with a `FIELD_OF_VIEW_DEG` camera."""
    target = 0.5 * (points_W.min(axis=0) + points_W.max(axis=0))
    radius = max(float(np.max(np.linalg.norm(points_W - target, axis=1))), 0.005)
    R_WF = surface.frames(surface.coordinates(target[None])[:, :2])[0]
    back, normal = -R_WF[:, 1], R_WF[:, 2]
    distance = radius / (FRAME_FILL * math.tan(math.radians(FIELD_OF_VIEW_DEG) / 2))
    el = math.radians(ELEVATION_DEG)
    return target + distance * (math.cos(el) * back + math.sin(el) * normal), target


def _arrow(radius: float = 0.0006) -> tuple[np.ndarray, np.ndarray]:
    """A unit-length arrow along +z from the origin, as (vertices (3, N), faces (3, M)):
    a square shaft and a square head (scaled along z by the force)."""
    shaft, head, tip = 0.75, 2.5 * radius, 1.0
    square = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    v = [np.c_[radius * square, np.zeros(4)], np.c_[radius * square, np.full(4, shaft)]]
    v += [np.c_[head * square, np.full(4, shaft)], [[0.0, 0.0, tip]]]
    vertices = np.vstack(v)
    faces = []
    for i in range(4):
        j = (i + 1) % 4
        faces += [[i, j, 4 + j], [i, 4 + j, 4 + i]]  # the shaft's sides
        faces += [[8 + i, 8 + j, 12]]  # the head's sides
        faces += [[8 + i, 12, 8 + j]]
    faces += [[0, 2, 1], [0, 3, 2], [8, 9, 10], [8, 10, 11]]
    return vertices.T.copy(), np.asarray(faces, dtype=np.int32).T.copy()


def _add_fixed_parts(meshcat: Meshcat, plan) -> np.ndarray:
    """Clears the replay's folder and adds what does not move: the commanded path, the
    force arrow's mesh and the camera's lens. Returns where the command draws (K, 3): the
    camera's points while there is no mark yet."""
    command = plan.command
    meshcat.Delete(ROOT)
    path = command.at_times(np.arange(0.0, command.end_time, 5e-3)).T[_POSITION]
    meshcat.SetLine(f"{ROOT}/commanded_path", np.ascontiguousarray(path), 1.0, PATH_RGBA)
    vertices, faces = _arrow()
    meshcat.SetTriangleMesh(f"{ROOT}/force/arrow", vertices, faces, FORCE_RGBA)
    meshcat.SetCamera(Meshcat.PerspectiveCamera(fov=FIELD_OF_VIEW_DEG, near=0.005, far=20.0))
    drawing = command.values[:, index(Command, "stroke")] >= 0
    return command.values[drawing][:, _POSITION] if drawing.any() else path.T


def _arrow_poses(surface, p_W: np.ndarray, force_n: np.ndarray) -> list:
    """The force arrow's (pose, scale) for each normal force `force_n` (K,) at the surface
    points `p_W` (K, 3): beside the point on the camera's side (the tool would hide it
    there), along the normal."""
    R_WF = surface.frames(surface.coordinates(p_W)[:, :2])
    return [
        (
            RigidTransform(
                RotationMatrix.MakeFromOneVector(R[:, 2], 2), p - FORCE_ARROW_OFFSET_M * R[:, 1]
            ),
            [1.0, 1.0, FORCE_ARROW_M_PER_N * float(f)],
        )
        for p, f, R in zip(p_W, force_n, R_WF, strict=True)
    ]


def add_replay_scene(meshcat: Meshcat, animation, plan, result) -> None:
    """Adds the mark, the force arrow, the commanded path and the camera to `meshcat`'s
    scene and the recording `animation` of the run `result` of `plan`."""
    surface = plan.cell.surface
    log = result.log
    t = log["t"]
    drawn = _add_fixed_parts(meshcat, plan)
    # the mark, growing
    for k, piece in enumerate(mark_pieces(result.marks, t, surface, result.mark_mode)):
        name = f"{ROOT}/mark/{k:04d}"
        meshcat.SetTriangleColorMesh(name, piece.vertices, piece.faces, piece.colors)
        animation.SetProperty(0, name, "visible", False)
        animation.SetProperty(
            animation.frame(max(piece.t, animation.start_time())), name, "visible", True
        )
    # the normal force, at the tip's position each frame
    tip = np.c_[log["x"], log["y"], log["z"]]
    force = log["fz"]
    fps = animation.frames_per_second()
    frames = np.arange(animation.frame(t[-1]) + 1)
    rows = np.clip(np.searchsorted(t, frames / fps), 0, len(t) - 1)
    visible = force[rows] > FORCE_SHOWN_N
    poses = iter(_arrow_poses(surface, tip[rows[visible]], force[rows[visible]]))
    shown = None
    for frame, on in zip(frames.tolist(), visible.tolist(), strict=True):
        if on != shown:
            animation.SetProperty(frame, f"{ROOT}/force", "visible", on)
            shown = on
        if on:
            X, scale = next(poses)
            animation.SetTransform(frame, f"{ROOT}/force", X)
            animation.SetProperty(frame, f"{ROOT}/force/arrow", "scale", scale)
    # the camera, on the mark (or, with none, on the commanded drawing)
    on = result.marks[:, _AMOUNT] > 0 if len(result.marks) else np.zeros(0, bool)
    points = surface.point(result.marks[on][:, [_X, _Y]]) if on.any() else drawn
    meshcat.SetCameraPose(*camera_pose(surface, points))


class LiveView:
    """The replay's additions drawn into a served Meshcat while the run goes
    (``hcvae-run --meshcat``): the commanded path and the camera from the start, then
    the mark's new pieces and the force arrow from each batch of logged samples.

    The live mark is made from each batch alone (`MarkModel.marks_of`); the files' mark is
    the whole run's, which differs only in the first wear sample of each batch."""

    def __init__(self, meshcat: Meshcat, plan):
        self._meshcat, self._plan = meshcat, plan
        self._surface = plan.cell.surface
        self._pieces = 0
        self._camera = camera_pose(self._surface, _add_fixed_parts(meshcat, plan))
        meshcat.SetProperty(f"{ROOT}/force", "visible", False)
        self._connections = -1
        self._frame_new_browsers()

    def _frame_new_browsers(self) -> None:
        # Meshcat keeps the camera's position for a browser that connects later, not
        # its target: both are sent again whenever the browsers' count changes (Meshcat
        # tells no more; a browser that replaces another between two batches is missed)
        connections = self._meshcat.GetNumActiveConnections()
        if connections != self._connections:
            self._meshcat.SetCameraPose(*self._camera)
        self._connections = connections

    def update(self, t: np.ndarray, contacts: np.ndarray) -> None:
        """Draws the batch of contact samples (K, `signals.Contact`, world frame) at times
        `t`; the arrow stands at the newest patch's centre."""
        from drake_systems.surfaces import surface_contacts
        from hcvae_app.marks import MarkModel

        self._frame_new_browsers()
        if len(t) == 0:
            return
        mode = self._plan.tool.mark_mode
        contacts_uv = surface_contacts(contacts, self._surface)
        marks = MarkModel(p_WCenter=np.zeros(3), mode=mode).marks_of(contacts_uv)
        duration = float(t[-1] - t[0]) + 1e-9
        for piece in mark_pieces(marks, t, self._surface, mode, piece_s=duration):
            name = f"{ROOT}/mark/{self._pieces:05d}"
            self._meshcat.SetTriangleColorMesh(name, piece.vertices, piece.faces, piece.colors)
            self._pieces += 1
        f = float(contacts_uv[-1, index(Contact, "fz")])
        self._meshcat.SetProperty(f"{ROOT}/force", "visible", f > FORCE_SHOWN_N)
        if f > FORCE_SHOWN_N:
            centre = contacts[-1:, index(Contact, "cx") : index(Contact, "cz") + 1]
            ((X, scale),) = _arrow_poses(self._surface, centre, np.array([f]))
            self._meshcat.SetTransform(f"{ROOT}/force", X)
            self._meshcat.SetProperty(f"{ROOT}/force/arrow", "scale", scale)
