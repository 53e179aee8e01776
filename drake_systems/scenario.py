"""Configuration of one simulated run: the scenario and the controller gains.

Both are frozen dataclasses, saved into every run's summary.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from hcvae.tool import TOUCH_METHODS, check_tool

CONTACT_SOLVERS = ("auto", "tamsi", "sap", "similar", "lagged")
# Where the normal force gain Kf_z comes from: "contact", the tool's probed contact
# stiffness (`drake_systems.contact_stiffness`); "table2", `ControllerGains.kf` as given
# (its default is Table II's)
FORCE_GAINS = ("contact", "table2")
# The commanded height offsets a run accepts [mm]. Within it the tool starts and travels
# above the surface (TouchTrajectorySource keeps a clearance), a positive offset may
# leave no mark, and a deep negative one presses into the plate until the force control
# holds it or the safety stop ends the run.
HEIGHT_OFFSET_RANGE_MM = (-10.0, 10.0)
# The most characters a text may have: at the smallest letter size (8 mm) the shipped
# plate holds fewer; a longer text is refused at once, before its layout is tried
MAX_TEXT_CHARACTERS = 400
# Table II's nominal inertias of the DOB [kg m^2], for the shipped arm6 (made to match)
TABLE_II_INERTIA = (1.6, 0.72, 0.32, 0.3, 0.3, 0.04)


# Surface following (`Scenario.surface_following`), measured on a 2 deg tilt the
# controller does not know of (docs/SWEEPS.md): the force error's integral's corner
# frequency [Hz] and the landing's last millimetre [s]
FOLLOWING_INTEGRAL_HZ = 2.0
FOLLOWING_APPROACH_S = 0.4


@dataclass(frozen=True)
class ControllerGains:
    """Task-space impedance control with force feedback and a joint-space DOB (Table II).

    Args:
        kp: proportional gains (x, y, z, rx, ry, rz) [1/s^2].
        kd: derivative gains [1/s].
        kf: force gains [m/(N s^2)]; only z (the surface normal) is used.
        nominal_inertia: the DOB's nominal joint inertias I [kg m^2], one per joint; None
            takes the arm's own: Table II for the shipped arm6, any other arm's
            joint-space mass matrix at the start pose (`dynamics.resolved_gains`).
        nominal_mass_matrix: the nominal inertia as a full matrix (n x n, row-major), its
            diagonal `nominal_inertia`: the impedance's torque M_n q''_ref and the DOB's
            model couple the joints as the arm does. None: the diagonal alone (Table II's
            per-joint DOB).
        velocity_filter_hz: g, the cut-off of the pseudo-derivative velocity filter.
        dob_cutoff_hz: cut-off of the disturbance observer's low-pass filter (Table II
            gives none; the plate's stiff contact needs one faster than g, docs/DESIGN.md).
        acceleration_feedforward: add the command's acceleration to the reference.
        gravity_feedforward: add the model's gravity torque, so that the DOB only has to
            estimate what the model does not know.
        disturbance_observer: compensate the DOB's disturbance estimate; False leaves
            the impedance law on the nominal inertias alone (what the DOB buys).
        sensor_tare_s: the controller takes the mean force the sensor reads over the
            first this many seconds, the tool hovering in the air, as its zero (a real
            cell tares its sensor before contact); 0 takes the sensor as it reads.
        posture_kp, posture_kd: a 7-DOF arm's null-space posture gains.
        damping_feedforward: compensate the model's joint damping.
        force_integral_hz: the corner frequency of an integral of the force error
            (Kf (e + 2 pi f_i int e)), taken while a force is commanded and the tool
            touches; 0 (Table II): none.
        force_integral_limit_m: the integral's bound, as the height error it may make
            up under Kp_z.
        surface_estimation: estimate the work piece's slope along the surface's u and v
            from where the tool touches (recursive least squares of the tip's normal
            velocity on its travel) and move the command's normal height and velocity
            along it, so that the normal damping does not fight a surface that is not
            where the model says.
        friction_feedforward: the fraction of the contact force along the surface that
            the wrist sensor reads (the work piece's friction; the tool's weight and its
            inertia at the command's acceleration taken out) compensated through the tip
            Jacobian, J_v^T (-f_t), in contact only, and kept out of the DOB's input (which
            would compensate it a second time); 0: none (Table II; a Scenario sets 1,
            `Scenario.friction_compensation`).
        friction_filter_hz: the cut-off of that force's first-order low-pass.
    """

    kp: tuple[float, ...] = (500.0, 500.0, 100.0, 600.0, 600.0, 600.0)  # Table II
    kd: tuple[float, ...] = (35.0, 35.0, 200.0, 60.0, 60.0, 60.0)  # Table II
    kf: tuple[float, ...] = (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)  # Table II
    nominal_inertia: tuple[float, ...] | None = None  # None: Table II on arm6
    nominal_mass_matrix: tuple[float, ...] | None = None
    velocity_filter_hz: float = 10.0  # Table II, g
    dob_cutoff_hz: float = 40.0
    acceleration_feedforward: bool = True
    gravity_feedforward: bool = True
    disturbance_observer: bool = True
    sensor_tare_s: float = 0.2
    posture_kp: float = 25.0
    posture_kd: float = 10.0
    damping_feedforward: bool = True
    force_integral_hz: float = 0.0
    force_integral_limit_m: float = 2e-3
    surface_estimation: bool = False
    friction_feedforward: float = 0.0
    friction_filter_hz: float = 40.0

    def __post_init__(self):
        for name in ("kp", "kd", "kf"):
            v = getattr(self, name)
            if len(v) != 6:
                raise ValueError(f"{name} needs 6 values, got {len(v)}")
            if any(x < 0 for x in v):
                raise ValueError(f"{name} must be non-negative")
        if self.nominal_inertia is not None:
            if len(self.nominal_inertia) not in (6, 7):
                raise ValueError("nominal_inertia needs one value per joint (6 or 7)")
            if min(self.nominal_inertia) <= 0:
                raise ValueError("nominal_inertia must be positive")
        if self.nominal_mass_matrix is not None:
            n = 0 if self.nominal_inertia is None else len(self.nominal_inertia)
            M = np.asarray(self.nominal_mass_matrix, dtype=float)
            if n == 0 or M.size != n * n:
                raise ValueError("nominal_mass_matrix needs n x n values with nominal_inertia's n")
            M = M.reshape(n, n)
            if not np.allclose(np.diag(M), self.nominal_inertia) or not np.allclose(M, M.T):
                raise ValueError(
                    "nominal_mass_matrix must be symmetric, its diagonal nominal_inertia"
                )
            if np.min(np.linalg.eigvalsh(M)) <= 0:
                raise ValueError("nominal_mass_matrix must be positive definite")
        if not (self.posture_kp >= 0 and self.posture_kd >= 0):
            raise ValueError("the posture gains must not be negative")
        if self.velocity_filter_hz <= 0 or self.dob_cutoff_hz <= 0:
            raise ValueError("filter cut-offs must be positive")
        if not (math.isfinite(self.sensor_tare_s) and self.sensor_tare_s >= 0):
            raise ValueError("sensor_tare_s must not be negative")
        if not (math.isfinite(self.force_integral_hz) and self.force_integral_hz >= 0):
            raise ValueError("force_integral_hz must not be negative")
        if not (math.isfinite(self.force_integral_limit_m) and self.force_integral_limit_m >= 0):
            raise ValueError("force_integral_limit_m must not be negative")
        if not (math.isfinite(self.friction_filter_hz) and self.friction_filter_hz > 0):
            raise ValueError("friction_filter_hz must be positive")
        if not 0.0 <= self.friction_feedforward <= 1.0:
            raise ValueError("friction_feedforward must be in [0, 1]")

    def without_force_feedback(self) -> ControllerGains:
        return ControllerGains(**{**asdict(self), "kf": (0.0,) * 6})


# The faults of a real cell a run can inject: name -> (Faults field, unit). The no-fault
# value of each is its field's default.
FAULTS = {
    "sensor-noise": ("sensor_noise_n", "N RMS"),
    "sensor-bias": ("sensor_bias_n", "N"),
    "sensor-delay": ("sensor_delay_ms", "ms"),
    "actuation-delay": ("actuation_delay_ms", "ms"),
    "tilt": ("tilt_deg", "deg"),
    "friction": ("friction_factor", "x"),
    "tool-mass": ("tool_mass_factor", "x"),
    "link-mass": ("link_mass_factor", "x"),
    "torque-limit": ("torque_limit_nm", "N m"),
}


@dataclass(frozen=True)
class Faults:
    """What differs between the real cell and the controller's model of it.

    Args:
        sensor_noise_n: white noise on each force axis of the wrist sensor [N RMS].
        sensor_bias_n: a constant offset of the sensor's force along the tool axis [N].
        sensor_delay_ms: the sensor's signal arrives this late (whole time steps).
        actuation_delay_ms: the torque reaches the motors this late (whole time steps).
        tilt_deg: the work piece is tilted about its x axis by this much, unknown to
            the commands.
        friction_factor: the work piece's friction coefficients, times this.
        tool_mass_factor: the tool's true mass and inertia against the controller's.
        link_mass_factor: the arm's true link masses and inertias against its model's.
        torque_limit_nm: the motors saturate at this torque, unknown to the controller.
    """

    sensor_noise_n: float = 0.0
    sensor_bias_n: float = 0.0
    sensor_delay_ms: float = 0.0
    actuation_delay_ms: float = 0.0
    tilt_deg: float = 0.0
    friction_factor: float = 1.0
    tool_mass_factor: float = 1.0
    link_mass_factor: float = 1.0
    torque_limit_nm: float = math.inf

    def __post_init__(self):
        for name, (field_name, unit) in FAULTS.items():
            value = getattr(self, field_name)
            if not isinstance(value, int | float) or math.isnan(value):
                raise ValueError(f"fault {name}: {value!r} is not a number [{unit}]")
            if (
                field_name in ("sensor_noise_n", "sensor_delay_ms", "actuation_delay_ms")
                and value < 0
            ):
                raise ValueError(f"fault {name}: {value:g} {unit} must not be negative")
            if field_name.endswith("_factor") or field_name == "torque_limit_nm":
                if not value > 0:
                    raise ValueError(f"fault {name}: {value:g} {unit} must be positive")
            elif not math.isfinite(value):
                raise ValueError(f"fault {name}: {value:g} {unit} must be finite")
        if not abs(self.tilt_deg) <= 30:
            raise ValueError(f"fault tilt: {self.tilt_deg:g} deg is more than 30 deg")

    @classmethod
    def parse(cls, specs: list[str] | tuple[str, ...]) -> Faults:
        """Faults from ``NAME:VALUE`` strings (e.g. "sensor-noise:0.05"); "none" adds none.

        Raises:
            ValueError: an unknown fault name, or a value that is not a number.
        """
        values = {}
        for spec in specs:
            if spec.strip() == "none":
                continue
            name, sep, text = spec.partition(":")
            if name not in FAULTS or not sep:
                raise ValueError(
                    f"unknown fault {spec!r}; expected NAME:VALUE with NAME one of "
                    + ", ".join(FAULTS)
                    + " (or none)"
                )
            try:
                values[FAULTS[name][0]] = float(text)
            except ValueError:
                raise ValueError(f"fault {name}: {text!r} is not a number") from None
        return cls(**values)

    def active(self) -> dict[str, float]:
        """The faults that differ from the nominal cell, by name."""
        nominal = Faults()
        return {
            name: getattr(self, f)
            for name, (f, _) in FAULTS.items()
            if getattr(self, f) != getattr(nominal, f)
        }

    def label(self) -> str:
        """ "none", or the active faults as NAME:VALUE joined by "+"."""
        return "+".join(f"{k}:{v:g}" for k, v in self.active().items()) or "none"


def _shown(text: str, limit: int = 40) -> str:
    """`text` as a message shows a user's input: quoted, cut to `limit` characters."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _f(default, help: str, **metadata):
    """A Scenario field: its default and its help, the one text of it that the CLI, the
    sweep and docs/SCENARIO.md show (`hcvae_common.typed`)."""
    if isinstance(default, type):
        return field(default_factory=default, metadata={"help": help, **metadata})
    return field(default=default, metadata={"help": help, **metadata})


@dataclass(frozen=True)
class Scenario:
    """One run of the letter-writing station, as a scenario file holds it.

    Each field's meaning is its ``help`` below; `hcvae-run --help`, the sweep's axes and
    docs/SCENARIO.md all read it from there. Nothing here reads a file: the models, the
    tool, the cell and the start pose are resolved once, by `drake_systems.plan.make_plan`.
    """

    char: str = _f("A", "the letter (a stroke-order model)")
    touch: str = _f(
        "pen-short",
        "the touch (a CVAE_traj model): pen-short, pen-long, grinding-short, grinding-long "
        "(short and long: the pen's), or one of --models",
    )
    tool: str | None = _f(None, "pen or grinder; none: the tool the touch was learned with")
    height_offset_mm: float = _f(
        0.0,
        "the work piece's real height minus where the commands expect it [mm], from "
        f"{HEIGHT_OFFSET_RANGE_MM[0]:g} to {HEIGHT_OFFSET_RANGE_MM[1]:g} (Fig. 17's offsets; "
        "positive: the tool is commanded that much higher)",
    )
    force_control: bool = _f(
        True, "use the force reference (the force gain Kf); off: control without force information"
    )
    force_gain: str = _f(
        "contact",
        "the normal force gain Kf_z: contact (from the tool's contact stiffness on the work "
        "piece, probed at the touch's mean force, so that the force loop is equally quick on "
        "every tool and surface) or table2 (the paper's Table II: gains.kf as given, 0.15)",
    )
    contact_solver: str = _f(
        "auto",
        "Drake's discrete contact approximation: tamsi, sap, similar, lagged, or auto (TAMSI, "
        "unless the arm's joint damping needs SAP's implicit treatment: then lagged)",
        flag="--solver",
    )
    seed: int | None = _f(None, "sample z_point and z_traj with this seed; none: z = 0 at both")
    gains: ControllerGains = _f(
        ControllerGains, "the controller's gains (`ControllerGains`)", flag=None
    )
    safety_force_n: float = _f(60.0, "the run stops when the contact force exceeds this [N]")
    model_dir: str | None = _f(
        None,
        "a folder of checkpoints searched before the shipped ones",
        flag="--models",
        metavar="DIR",
    )
    touch_method: str = _f(
        "cvae", "the touch model's kind: cvae (CVAE_traj), or the baselines promp or dmp"
    )
    dob: bool = _f(
        True,
        "compensate the disturbance observer's estimate; off: impedance on the nominal "
        "inertias alone (what the DOB buys)",
    )
    surface_following: bool = _f(
        False,
        "for a work piece whose pose is not known exactly: land slowly, integrate the force "
        "error and follow the surface's estimated slope; off: the paper's law",
    )
    friction_compensation: bool = _f(
        True,
        "compensate the work piece's friction that the wrist sensor reads (through the tip "
        "Jacobian, in contact); off: the paper's law",
    )
    faults: Faults = _f(
        Faults, "what differs between the simulated cell and the controller's model", flag=None
    )
    time_step_s: float = _f(1e-3, "the plant's and every system's period [s] (Table II's Ts)")
    text: str | None = _f(
        None,
        'a text to write instead of --char, e.g. "HELLO WORLD": its characters in lines that '
        "fit the work piece",
    )
    size_mm: float | None = _f(
        None,
        "the letter height [mm], or an SVG drawing's height; none: a letter at its model's "
        "size, a text at 40 mm or smaller to fit, a drawing at its own size (an SVG sized in "
        "mm, cm or in) or the largest that fits, at most 60 mm",
    )
    svg: str | None = _f(
        None,
        "an SVG file to draw instead of --char: its paths flattened, ordered to shorten the "
        "pen-up travel, fitted on the work piece, each written with the touch",
        metavar="FILE.svg",
    )
    path_on_surface: str | None = _f(
        None,
        "a file of polylines to draw or grind along instead of --char (a seam, an edge): rows "
        "of u, v on the work piece's surface, or x, y, z near it in the work piece's frame (a "
        "mesh's own) [m], projected onto it; a blank line starts another polyline",
        metavar="FILE",
    )
    hatch_mm: float | None = _f(
        None,
        "fill each closed path of --svg or --path-on-surface with lines this far apart [mm], "
        "besides its outline; none: the outline alone",
    )
    force_n: float | None = _f(
        None,
        "the normal force a drawing or a path is pressed with [N]; none: the tool's "
        "(`hcvae.tool.ToolSpec.drawing_force_n`)",
    )
    arm: str = _f(
        "arm6",
        "the arm: arm6 (shipped), xarm6, panda or iiwa (pybullet_data), or a URDF/SDF path "
        "of any 6- or 7-DOF arm",
    )
    flange: str | None = _f(
        None, "the arm's link the tool is welded to; none: the last link of its chain"
    )
    base_pose: tuple[float, ...] = _f(
        (0.0,) * 6,
        "where the arm's root is welded: x, y, z [m], roll, pitch, yaw [rad]",
        metavar="X,Y,Z,R,P,Y",
    )
    surface: str = _f(
        "plate", "the work piece: plate, tilted:DEG, cylinder:RADIUS_M or mesh:PATH.obj"
    )
    work_piece: tuple[float, ...] | None = _f(
        None,
        "the work piece's centre in the world [m]; none: arm6's shipped place, or a place "
        "in the arm's dexterous workspace",
        metavar="X,Y,Z",
    )

    def __post_init__(self):
        """Every field checked; a bad one raises ValueError("<field>: why"), which the
        CLI shows with the field's flag and a scenario file with the file's name."""
        from drake_systems.surface_spec import SurfaceError, SurfaceSpec

        def fail(field_name: str, why: str):
            raise ValueError(f"{field_name}: {why}")

        if len(self.char.strip()) != 1 or self.char.strip() != self.char:
            fail("char", f"{_shown(self.char)} is not one character (several: use text)")
        try:
            SurfaceSpec.parse(self.surface)
        except SurfaceError as e:
            fail("surface", str(e))
        if len(self.base_pose) != 6 or not all(math.isfinite(v) for v in self.base_pose):
            fail(
                "base_pose",
                f"the base pose needs 6 finite numbers (x, y, z, roll, pitch, yaw), got "
                f"{self.base_pose}",
            )
        if self.work_piece is not None and (
            len(self.work_piece) != 3 or not all(math.isfinite(v) for v in self.work_piece)
        ):
            fail(
                "work_piece",
                f"the work piece's centre needs 3 finite numbers, got {self.work_piece}",
            )
        if self.tool is not None:
            try:
                check_tool(self.tool)
            except ValueError as e:
                fail("tool", str(e))
        if self.touch_method not in TOUCH_METHODS:
            fail(
                "touch_method",
                f"unknown touch method {_shown(self.touch_method)}; available: "
                + ", ".join(TOUCH_METHODS),
            )
        if self.force_gain not in FORCE_GAINS:
            fail(
                "force_gain",
                f"unknown force gain {_shown(self.force_gain)}; available: "
                + ", ".join(FORCE_GAINS),
            )
        if self.force_gain == "contact" and self.gains.kf != ControllerGains().kf:
            fail(
                "force_gain",
                "contact derives the force gain from the contact stiffness; give force_gain: "
                "table2 (--force-gain table2) to use gains.kf as written",
            )
        if self.contact_solver not in CONTACT_SOLVERS:
            fail(
                "contact_solver",
                f"unknown contact solver {_shown(self.contact_solver)}; available: "
                + ", ".join(CONTACT_SOLVERS),
            )
        lo, hi = HEIGHT_OFFSET_RANGE_MM
        if not (math.isfinite(self.height_offset_mm) and lo <= self.height_offset_mm <= hi):
            fail(
                "height_offset_mm",
                f"height offset {self.height_offset_mm} mm is outside the accepted range "
                f"[{lo:g}, {hi:g}] mm",
            )
        if self.seed is not None and not 0 <= self.seed < 2**63:
            fail("seed", f"{self.seed} is not a seed (a whole number from 0)")
        if not (math.isfinite(self.safety_force_n) and self.safety_force_n > 0):
            fail("safety_force_n", f"must be a positive force [N], got {self.safety_force_n}")
        if not (math.isfinite(self.time_step_s) and 1e-5 <= self.time_step_s <= 0.01):
            fail("time_step_s", f"must be from 1e-5 to 0.01 s, got {self.time_step_s}")
        if self.text is not None:
            if not self.text.strip():
                fail("text", "the text is empty")
            if len(self.text) > MAX_TEXT_CHARACTERS:
                fail(
                    "text",
                    f"{len(self.text)} characters, more than any work piece holds (at most "
                    f"{MAX_TEXT_CHARACTERS}): {_shown(self.text)}",
                )
        if self.size_mm is not None and not (math.isfinite(self.size_mm) and self.size_mm > 0):
            fail("size_mm", f"the letter size must be positive, got {self.size_mm} mm")
        self._check_drawing(fail)

    def _check_drawing(self, fail) -> None:
        """The drawing's fields: one of text, svg and path_on_surface, and the hatch and
        the force only with a drawing."""
        given = [n for n in ("text", "svg", "path_on_surface") if getattr(self, n) is not None]
        if len(given) > 1:
            fail(given[1], f"give one of text, svg and path_on_surface, not {' and '.join(given)}")
        if self.path_on_surface is not None and self.size_mm is not None:
            fail("size_mm", "a path on the surface is drawn at its own coordinates: give no size")
        if self.svg is not None and not self.svg.lower().endswith(".svg"):
            fail("svg", f"{_shown(self.svg)} is not an .svg file")
        if self.hatch_mm is not None:
            if self.drawing is None:
                fail("hatch_mm", "hatching fills the closed paths of svg or path_on_surface")
            if not (math.isfinite(self.hatch_mm) and 0.5 <= self.hatch_mm <= 50):
                fail(
                    "hatch_mm", f"the hatch spacing must be from 0.5 to 50 mm, got {self.hatch_mm}"
                )
        if self.force_n is not None:
            if self.drawing is None:
                fail(
                    "force_n",
                    "a letter's force is its stroke-order model's; force_n is a drawing's",
                )
            if not (math.isfinite(self.force_n) and self.force_n > 0):
                fail("force_n", f"the force must be positive, got {self.force_n} N")

    @property
    def drawing(self) -> str | None:
        """The file of the drawing the run writes (an SVG or a path file), or None: it
        writes characters."""
        return self.svg if self.svg is not None else self.path_on_surface

    @property
    def is_text(self) -> bool:
        """Whether the run lays characters out (a text, or a letter at a given size)."""
        return self.drawing is None and (self.text is not None or self.size_mm is not None)

    @property
    def characters(self) -> str:
        """What is written: the text, or the one letter."""
        return self.text if self.text is not None else self.char

    @property
    def label(self) -> str:
        """The run's name: the letter, the text with spaces as underscores, or the
        drawing's file name without its suffix."""
        if self.drawing is not None:
            from pathlib import PurePath

            return "_".join(PurePath(self.drawing).stem.split()) or "drawing"
        return "_".join(self.characters.split())

    def effective_gains(self) -> ControllerGains:
        gains = self.gains if self.force_control else self.gains.without_force_feedback()
        if not self.dob:
            gains = replace(gains, disturbance_observer=False)
        if not self.friction_compensation:
            gains = replace(gains, friction_feedforward=0.0)
        elif self.force_control and not gains.friction_feedforward:
            gains = replace(gains, friction_feedforward=1.0)
        if self.surface_following:
            gains = replace(
                gains,
                force_integral_hz=gains.force_integral_hz or FOLLOWING_INTEGRAL_HZ,
                surface_estimation=True,
            )
        return gains

    @property
    def approach_s(self) -> float:
        """How long the tool takes over its last millimetre onto the surface (0: it
        lowers in one motion, `hcvae.robot_command.to_robot_command`)."""
        return FOLLOWING_APPROACH_S if self.surface_following else 0.0

    def to_dict(self) -> dict:
        d = asdict(self)
        if not math.isfinite(self.faults.torque_limit_nm):  # JSON has no infinity
            d["faults"]["torque_limit_nm"] = None
        d["fault"] = self.faults.label()
        return d
