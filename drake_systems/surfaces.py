"""The work pieces a letter is written on, each with its own 2D coordinates (u, v).

A surface is placed with its frame S at the work piece's centre, z_S the outward normal
there. It maps surface coordinates (u, v) and a height h along the normal to the world
(`point`), gives the frame at a point (`frames`: columns the u tangent, the v tangent
and the normal), and maps a world point back (`coordinates`). The touch is drawn in
(u, v), so a letter's size is the same on every surface; on the plate, u and v are x
and y of the plate frame.

- ``plate``: the flat plate, as the paper's;
- ``tilted:DEG``: the plate rotated about its x axis by DEG degrees;
- ``cylinder:RADIUS_M``: a convex cylinder, its axis along x, its top line through the
  centre; u runs along the axis and v around it (arc length), so the letter is wrapped
  around it and its unrolled picture is the letter;
- ``mesh:PATH.obj``: the letter projected onto the mesh along the normal of its
  tangent plane at the centre (the mesh's highest point above its bounding box's
  centre); u, v are that plane's coordinates.

Each is compliant hydroelastic with the same stiffness near the surface: Drake's
pressure field rises from 0 at the surface to the hydroelastic modulus E at the
geometry's deepest point, so E is set to `PRESSURE_GRADIENT_PA_PER_M` times that depth
(the plate's 5 mm half thickness, the cylinder's radius, the hull's depth under the
centre). Drake represents a compliant ``.obj`` by its convex hull: a mesh whose hull
differs from it under the letter is refused.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    Box,
    Cylinder,
    Mesh,
    ProximityProperties,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import CoulombFriction

from drake_systems.signals import Contact, index
from drake_systems.surface_spec import SurfaceError, SurfaceSpec

PLATE_SIZE_M = (0.2, 0.2, 0.01)  # the plate (and a cylinder's length along its axis)
PRESSURE_GRADIENT_PA_PER_M = 2e9  # the plate's: E = 1e7 Pa over its 5 mm half thickness
FRICTION = 0.3
DISSIPATION_S_PER_M = 5.0  # Hunt-Crossley
RELAXATION_TIME_S = 0.01
CYLINDER_RESOLUTION_M = 0.002
MAX_WRAP_RAD = math.radians(60)  # a letter on a cylinder stays within +-60 deg of the top
HULL_TOLERANCE_M = 1e-4  # a mesh may differ from its convex hull this much under a letter
_COLOR = np.array([0.78, 0.8, 0.82, 1.0])


class Surface:
    """A work piece placed in the world (see the module docstring). Subclasses give the
    local geometry in S: `_local` (points and frames) and `_local_coordinates`."""

    spec: SurfaceSpec
    _R_SP, _p_SP = np.eye(3), np.zeros(3)  # the work piece's own frame P in S (`project`)

    def __init__(self, spec: SurfaceSpec, X_WS: RigidTransform):
        self.spec = spec
        self.X_WS = X_WS
        self._R = X_WS.rotation().matrix()
        self._p = X_WS.translation()

    # the map between (u, v, h) and the world
    def point(self, uv: np.ndarray, h: np.ndarray | float = 0.0) -> np.ndarray:
        """(K, 3) world points at surface coordinates `uv` (K, 2), `h` along the normal."""
        uv = np.atleast_2d(np.asarray(uv, dtype=float))
        p_S, R_SF = self._local(uv)
        p_S = p_S + np.asarray(h, dtype=float).reshape(-1, 1) * R_SF[:, :, 2]
        return p_S @ self._R.T + self._p

    def frames(self, uv: np.ndarray) -> np.ndarray:
        """(K, 3, 3) frames R_WF at `uv`: columns the u tangent, the v tangent, the normal."""
        _, R_SF = self._local(np.atleast_2d(np.asarray(uv, dtype=float)))
        return np.einsum("ij,kjl->kil", self._R, R_SF)

    def coordinates(self, p_W: np.ndarray) -> np.ndarray:
        """(K, 3) surface coordinates (u, v, h) of world points (K, 3)."""
        p_S = (np.atleast_2d(np.asarray(p_W, dtype=float)) - self._p) @ self._R
        return self._local_coordinates(p_S)

    def project(self, p_P: np.ndarray) -> np.ndarray:
        """(K, 3) surface coordinates (u, v, h) of points (K, 3) given in the work
        piece's own frame P: a mesh's, the frame its .obj is written in; any other's,
        the surface frame S at its centre (z the outward normal)."""
        p_S = np.atleast_2d(np.asarray(p_P, dtype=float)) @ self._R_SP.T + self._p_SP
        return self._local_coordinates(p_S)

    def normal_force(self, force_W: np.ndarray, p_W: np.ndarray) -> np.ndarray:
        """(K,) the component of forces (K, 3) along the normal at the points (K, 3)."""
        uv = self.coordinates(p_W)[:, :2]
        return np.einsum("ki,ki->k", force_W, self.frames(uv)[:, :, 2])

    def tangent_map(self, uv: np.ndarray, h: np.ndarray, eps: float = 1e-5) -> np.ndarray:
        """(K, 3, 3) d point / d (u, v, h), by central differences (the plate's is exact)."""
        uv, h = np.atleast_2d(uv), np.asarray(h, dtype=float)
        du, dv = np.array([eps, 0.0]), np.array([0.0, eps])
        cols = [
            (self.point(uv + du, h) - self.point(uv - du, h)) / (2 * eps),
            (self.point(uv + dv, h) - self.point(uv - dv, h)) / (2 * eps),
            self.frames(uv)[:, :, 2],
        ]
        return np.stack(cols, axis=2)

    # what each kind gives
    half_extent_uv: np.ndarray  # where a drawing may go, |u|, |v| [m]

    def _local(self, uv):
        raise NotImplementedError

    def _local_coordinates(self, p_S):
        raise NotImplementedError

    def add_to(self, plant, *, friction_factor: float = 1.0, X_SS_real=None):
        """Registers the work piece's collision and visual geometry on the world body.
        `X_SS_real`: the real work piece's pose error (a tilt fault), applied about
        the surface's centre."""
        shape, X_SG, depth = self._geometry()
        X_WS = self.X_WS if X_SS_real is None else self.X_WS.multiply(X_SS_real)
        X_WG = X_WS.multiply(X_SG)
        props = ProximityProperties()
        AddCompliantHydroelasticProperties(
            resolution_hint=self._resolution_hint(),
            hydroelastic_modulus=PRESSURE_GRADIENT_PA_PER_M * depth,
            properties=props,
        )
        mu = FRICTION * friction_factor
        AddContactMaterial(DISSIPATION_S_PER_M, None, CoulombFriction(mu, mu), props)
        props.AddProperty("material", "relaxation_time", RELAXATION_TIME_S)
        world = plant.world_body()
        plant.RegisterCollisionGeometry(world, X_WG, shape, "work_piece", props)
        plant.RegisterVisualGeometry(world, X_WG, shape, "work_piece_visual", _COLOR)

    def _resolution_hint(self) -> float:
        return CYLINDER_RESOLUTION_M

    def _geometry(self):
        """(shape, X_SG, depth): the shape, its pose in S, its depth under the centre."""
        raise NotImplementedError

    def summary(self) -> dict:
        return {
            "surface": self.spec.label,
            "X_WS_xyz_m": self._p.tolist(),
            "X_WS_rpy_rad": RollPitchYaw(self.X_WS.rotation()).vector().tolist(),
            "half_extent_uv_m": np.asarray(self.half_extent_uv).tolist(),
        }


class Plate(Surface):
    """The flat plate (tilted or not: the tilt is in X_WS)."""

    half_extent_uv = np.array(PLATE_SIZE_M[:2]) / 2

    def _local(self, uv):
        K = len(uv)
        return np.c_[uv, np.zeros(K)], np.broadcast_to(np.eye(3), (K, 3, 3)).copy()

    def _local_coordinates(self, p_S):
        return p_S.copy()

    def tangent_map(self, uv, h, eps=1e-5):
        return np.broadcast_to(self._R, (len(np.atleast_2d(uv)), 3, 3)).copy()

    def _geometry(self):
        w, d, t = PLATE_SIZE_M
        return Box(w, d, t), RigidTransform([0.0, 0.0, -t / 2]), t / 2

    def _resolution_hint(self):
        return 1.0  # a box's compliant mesh ignores it


class CylinderSurface(Surface):
    """A convex cylinder of `radius`, axis along x_S, its top line through the origin."""

    def __init__(self, spec, X_WS):
        super().__init__(spec, X_WS)
        self.radius = float(spec.value)
        self.half_extent_uv = np.array(
            [PLATE_SIZE_M[0] / 2, min(PLATE_SIZE_M[1] / 2, self.radius * MAX_WRAP_RAD)]
        )

    def _local(self, uv):
        r, theta = self.radius, uv[:, 1] / self.radius
        s, c = np.sin(theta), np.cos(theta)
        p = np.c_[uv[:, 0], r * s, r * c - r]
        K = len(uv)
        R = np.zeros((K, 3, 3))
        R[:, 0, 0] = 1.0
        R[:, 1, 1], R[:, 2, 1] = c, -s
        R[:, 1, 2], R[:, 2, 2] = s, c
        return p, R

    def _local_coordinates(self, p_S):
        y, z = p_S[:, 1], p_S[:, 2] + self.radius
        return np.c_[p_S[:, 0], self.radius * np.arctan2(y, z), np.hypot(y, z) - self.radius]

    def _geometry(self):
        X_SG = RigidTransform(RotationMatrix.MakeYRotation(math.pi / 2), [0, 0, -self.radius])
        return Cylinder(self.radius, PLATE_SIZE_M[0]), X_SG, self.radius


class MeshSurface(Surface):
    """An .obj work piece (see the module docstring); `X_WS` places its tangent plane's
    frame at the centre."""

    def __init__(self, spec, X_WS):
        super().__init__(spec, X_WS)
        self.mesh, self.X_SM = _load_mesh(Path(spec.value))
        hull = self.mesh.convex_hull
        self._top = _HeightField(self.mesh, self.X_SM)
        self._hull = _HeightField(hull, self.X_SM)
        self.half_extent_uv = self._top.half_extent
        self._R_SP, self._p_SP = self.X_SM.rotation().matrix(), self.X_SM.translation()
        c = hull.centroid
        self._depth = float(-(self.X_SM.multiply(c))[2])

    def _local(self, uv):
        return self._top.at(uv, self.spec.value)

    def _local_coordinates(self, p_S):
        # the point above (u, v) along its own normal: a fixed-point iteration from the
        # point straight above, converged for heights well under the radius of curvature
        uv = p_S[:, :2]
        for _ in range(4):
            p, R = self._top.at(uv, self.spec.value)
            n = R[:, :, 2]
            h = np.einsum("ki,ki->k", p_S - p, n)
            uv = p_S[:, :2] - h[:, None] * n[:, :2]
        return np.c_[uv, h]

    def check_convex_under(self, uv: np.ndarray) -> None:
        """Raises SurfaceError where the mesh differs from its convex hull (what Drake
        makes of a compliant .obj) at the points `uv` (K, 2)."""
        p, _ = self._top.at(uv, self.spec.value)
        q, _ = self._hull.at(uv, self.spec.value)
        gap = np.abs(p[:, 2] - q[:, 2])
        if gap.max() > HULL_TOLERANCE_M:
            k = int(np.argmax(gap))
            raise SurfaceError(
                f"--surface mesh:{self.spec.value}: the mesh is concave under the drawing "
                f"(its convex hull, which Drake's compliant contact uses, is {gap[k] * 1e3:.2f} mm "
                f"away at u, v = {uv[k, 0] * 1e3:.0f}, {uv[k, 1] * 1e3:.0f} mm)"
            )

    def _geometry(self):
        return Mesh(str(Path(self.spec.value).resolve())), self.X_SM, max(self._depth, 1e-3)


def _load_mesh(path: Path):
    """The mesh and X_SM, the pose of the mesh's frame in S (S at its top point above
    its bounding box's centre, z_S the normal there, x_S the mesh's x in that plane)."""
    import trimesh

    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as e:  # trimesh raises many kinds on a bad file
        raise SurfaceError(f"--surface mesh:{path}: cannot read it ({e})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise SurfaceError(f"--surface mesh:{path}: no triangles in it")
    # Drake's compliant contact fills the mesh's convex hull: a work piece must enclose a
    # volume (a single triangle or a flat sheet has none, and no hull to press into)
    extent = mesh.bounds[1] - mesh.bounds[0]
    if len(mesh.vertices) < 4 or extent.min() <= 1e-6 * max(extent.max(), 1e-12):
        raise SurfaceError(
            f"--surface mesh:{path}: the mesh is flat ({len(mesh.faces)} triangles, "
            f"{extent.min() * 1e3:.3g} mm thick): a work piece must enclose a volume"
        )
    centre = mesh.bounds.mean(axis=0)
    top = _HeightField(mesh, RigidTransform([-centre[0], -centre[1], 0.0]))
    p, R = top.at(np.zeros((1, 2)), str(path))
    n = R[0, :, 2]
    x = np.array([1.0, 0.0, 0.0]) - n[0] * n
    x /= np.linalg.norm(x)
    R_MS = np.c_[x, np.cross(n, x), n]
    p_MS = np.array([centre[0], centre[1], p[0, 2]])
    X_MS = RigidTransform(RotationMatrix(R_MS), p_MS)
    return mesh, X_MS.inverse()


class _HeightField:
    """The upward faces of a mesh seen along z of a frame S (X_SM: the mesh in S): for
    each (u, v), the point under it and the interpolated normal. matplotlib's triangle
    finder does the look-up (a trapezoid map, log time per point)."""

    def __init__(self, mesh, X_SM: RigidTransform):
        from matplotlib.tri import Triangulation

        R, p = X_SM.rotation().matrix(), X_SM.translation()
        vertices = mesh.vertices @ R.T + p
        normals = mesh.vertex_normals @ R.T
        up = (mesh.face_normals @ R.T)[:, 2] > 1e-6
        faces = mesh.faces[up]
        used, faces = np.unique(faces, return_inverse=True)
        faces = faces.reshape(-1, 3)
        self.vertices, self.normals = vertices[used], normals[used]
        self.tri = Triangulation(self.vertices[:, 0], self.vertices[:, 1], faces)
        self.finder = self.tri.get_trifinder()
        self.faces = faces
        # a drawing stays where the surface is within MAX_WRAP_RAD of the plane
        flat = self.vertices[self.normals[:, 2] > math.cos(MAX_WRAP_RAD), :2]
        lo, hi = flat.min(axis=0), flat.max(axis=0)
        self.half_extent = 0.9 * np.minimum(-lo, hi)

    def at(self, uv, label):
        uv = np.atleast_2d(uv)
        face = self.finder(uv[:, 0], uv[:, 1])
        if np.any(face < 0):
            k = int(np.argmax(face < 0))
            raise SurfaceError(
                f"--surface mesh:{label}: the drawing leaves the mesh at u, v = "
                f"{uv[k, 0] * 1e3:.0f}, {uv[k, 1] * 1e3:.0f} mm"
            )
        corners = self.vertices[self.faces[face]]  # (K, 3, 3)
        a, b, c = corners[:, 0, :2], corners[:, 1, :2], corners[:, 2, :2]
        # barycentric coordinates in the projection
        v0, v1, v2 = b - a, c - a, uv - a
        den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
        w1 = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den
        w2 = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den
        w = np.c_[1 - w1 - w2, w1, w2]
        z = np.einsum("kj,kj->k", w, corners[:, :, 2])
        n = np.einsum("kj,kji->ki", w, self.normals[self.faces[face]])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        t = np.c_[np.ones(len(uv)), np.zeros(len(uv)), np.zeros(len(uv))]
        t = t - n[:, :1] * n
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        return np.c_[uv, z], np.stack([t, np.cross(n, t), n], axis=2)


def make_surface(spec: str | SurfaceSpec, centre_W=(0.0, 0.0, 0.0)) -> Surface:
    """The surface of `spec` with its centre at `centre_W`, its normal there up (a tilt
    rotates it about its x axis).

    Raises:
        SurfaceError: an unknown kind, a bad value, an unreadable mesh.
    """
    spec = SurfaceSpec.parse(spec) if isinstance(spec, str) else spec
    R = RotationMatrix()
    if spec.kind == "tilted":
        R = RotationMatrix.MakeXRotation(math.radians(spec.value))
    X_WS = RigidTransform(R, np.asarray(centre_W, dtype=float))
    cls = {"plate": Plate, "tilted": Plate, "cylinder": CylinderSurface, "mesh": MeshSurface}
    return cls[spec.kind](spec, X_WS)


def surface_half_extent_m(spec: str | SurfaceSpec) -> np.ndarray:
    """|u|, |v| [m] a drawing may reach on the surface of `spec`, wherever it is placed."""
    return np.asarray(make_surface(spec).half_extent_uv)


def surface_contacts(contacts: np.ndarray, surface: Surface) -> np.ndarray:
    """Contact samples (K, `signals.Contact`) with the patch centre in the surface's
    coordinates (cx, cy = u, v; cz = the height h) and the force's z along the surface
    normal there, what the marks are made of (on the plate, x and y about its centre)."""
    out = np.array(contacts, dtype=float, copy=True)
    touching = out[:, index(Contact, "area")] > 0
    if touching.any():
        centre = out[touching, index(Contact, "cx") : index(Contact, "cz") + 1]
        force = out[touching, index(Contact, "fx") : index(Contact, "fz") + 1]
        out[touching, index(Contact, "fz")] = surface.normal_force(force, centre)
        out[touching, index(Contact, "cx") : index(Contact, "cz") + 1] = surface.coordinates(centre)
    return out
