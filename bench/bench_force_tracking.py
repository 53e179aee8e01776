"""The force loop's frequency response: how the normal force at the tool follows a
sinusoidal force command, 0.5 to 30 Hz, on each shipped arm and surface, with the pen
and the grinder, for the default force gain (derived from the contact stiffness,
`drake_systems.contact_stiffness`), for Table II's, and for a fixed stronger one (how
much margin the derived gain leaves).

Each point is one run: the letter's own command up to 0.3 s into its first stroke (the
tool on the work piece, the sensor tared), then the tool held there, the commanded force
its value there plus 10 % of it as a sine of the frequency under test, for 0.5 s of
settling and then at least 2 s and 6 periods. Over that window the command and the
measured normal force are each fitted with a constant, a sine and a cosine of the
frequency (least squares): the gain is the ratio of the two amplitudes, the phase the
measured force's against the command's (negative: behind), and `fit` the share of the
measured force's variance the sinusoid explains (1: the response is that sine alone).
Before those, each case's letter as its touch decodes it (`letters` in the file): its
`force_tracking`, force and tip RMSE, peak force and mark.

The learned touches oscillate the force at about 6 Hz (the pen) and 1.5 Hz (the
grinder): the gain there is what of the learned force reaches the work piece.

Usage: .venv/bin/python bench/bench_force_tracking.py [--out bench/results/force_tracking.json]
    [--figure docs/figures/force_bode.png] [--cases arm6-plate-pen,...]
    [--gains contact,table2,4]   (each: contact, table2, or a fixed Kf_z)
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from drake_systems.command_samples import CommandSamples
from drake_systems.plan import make_plan
from drake_systems.scenario import ControllerGains, Scenario
from drake_systems.signals import Command, index, span
from hcvae.pipeline import machine_description
from hcvae_common.atomic import atomic_write_text
from hcvae_common.cli import ArgumentParser

FREQUENCIES_HZ = (0.5, 1.0, 2.0, 4.0, 6.0, 10.0, 15.0, 20.0, 30.0)
# name: (char, touch, arm, surface)
CASES = {
    "arm6-plate-pen": ("A", "pen-short", "arm6", "plate"),
    "arm6-plate-grinder": ("W", "grinding-short", "arm6", "plate"),
    "arm6-tilted-pen": ("A", "pen-short", "arm6", "tilted:20"),
    "arm6-cylinder-pen": ("A", "pen-short", "arm6", "cylinder:0.1"),
    "xarm6-plate-pen": ("A", "pen-short", "xarm6", "plate"),
    "iiwa-tilted-pen": ("A", "pen-short", "iiwa", "tilted:20"),
    "panda-cylinder-pen": ("A", "pen-short", "panda", "cylinder:0.1"),
}
# the force gains compared: the derived one, Table II's, and a fixed Kf_z twice the
# derived one on the pen (how far the derived gain is from the loop's oscillating)
FORCE_GAINS = ("contact", "table2", "4")
INTO_STROKE_S, SETTLE_S, AMPLITUDE = 0.3, 0.5, 0.1
# a point whose sinusoid explains less of the measured force than this is no frequency
# response (the loop oscillates on its own): left out of the plot, kept in the file
MIN_FIT = 0.5
_FZ, _STROKE = index(Command, "fz"), index(Command, "stroke")
# the command's velocities and accelerations, zero where the tool is held
_RATES = (span(Command, "vx", "az"), span(Command, "wx", "alz"))


def sine_command(command: CommandSamples, frequency_hz: float) -> tuple[CommandSamples, float]:
    """`command` up to INTO_STROKE_S into its first stroke, then that point held (no
    velocity, no acceleration) with the force command's sine of `frequency_hz` on top.
    Returns the command and the time the sine starts."""
    drawing = np.flatnonzero((command.values[:, _STROKE] >= 0) & (command.values[:, _FZ] > 0))
    if not len(drawing):
        raise ValueError("the command never presses on the work piece")
    t_hold = float(command.times[drawing[0]]) + INTO_STROKE_S
    held = command.at(t_hold)
    for rates in _RATES:
        held[rates] = 0.0
    measure_s = max(2.0, 6.0 / frequency_hz)
    t_new = t_hold + 1e-3 * np.arange(1, int(round((SETTLE_S + measure_s) / 1e-3)) + 1)
    values = np.repeat(held[None, :], len(t_new), axis=0)
    values[:, _FZ] = held[_FZ] * (
        1.0 + AMPLITUDE * np.sin(2 * np.pi * frequency_hz * (t_new - t_hold))
    )
    before = command.times < t_hold
    times = np.r_[command.times[before], t_hold, t_new]
    values = np.vstack([command.values[before], held[None, :], values])
    return CommandSamples(times, values), t_hold


def sinusoid_fit(t: np.ndarray, y: np.ndarray, frequency_hz: float) -> tuple[complex, float]:
    """y ~ c + a sin(w t) + b cos(w t): the phasor a + i b and the share of y's variance
    the sinusoid explains."""
    w = 2 * np.pi * frequency_hz
    A = np.column_stack([np.ones_like(t), np.sin(w * t), np.cos(w * t)])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    residual = y - A @ coef
    var = float(np.var(y))
    return complex(coef[1], coef[2]), (1.0 - float(np.var(residual)) / var) if var > 0 else 0.0


def case_plan(case: str, gain: str):
    """The plan of `case` with the force gain `gain`: "contact" or "table2"
    (`Scenario.force_gain`), or a number, Table II's gains with that Kf_z."""
    char, touch, arm, surface = CASES[case]
    scenario = Scenario(char=char, touch=touch, arm=arm, surface=surface, force_gain="table2")
    if gain == "contact":
        scenario = replace(scenario, force_gain="contact")
    elif gain != "table2":
        kf = (0.0, 0.0, float(gain), 0.0, 0.0, 0.0)
        scenario = replace(scenario, gains=replace(ControllerGains(), kf=kf))
    return make_plan(scenario)


def _row(plan, gain: str, **fields) -> dict:
    return {"gain_rule": gain, "kf_z": plan.gains.kf[2], **fields}


def letter(case: str, gain: str) -> dict:
    """The case's letter as the touch decodes it: how its own force oscillation reaches
    the work piece (`force_tracking`), and what the gain costs or buys in position."""
    from hcvae_app.run import SimulationFailure, simulate

    plan = case_plan(case, gain)
    row = _row(plan, gain, case=case)
    try:
        s = simulate(plan, progress=False, record_html=False).summary
    except SimulationFailure as e:
        return {**row, "failure": str(e).split(";")[0]}
    keys = ("force_rmse_n", "position_rmse_xy_m", "max_force_n", "mark_completeness")
    return {
        **row,
        "force_tracking": s["force_tracking"],
        **{k: s[k] for k in keys},
        "failure": None,
    }


def one(case: str, gain: str, frequency_hz: float) -> dict:
    from hcvae_app.run import SimulationFailure, simulate

    plan = case_plan(case, gain)
    command, t_sine = sine_command(plan.command, frequency_hz)
    row = _row(plan, gain, case=case, frequency_hz=frequency_hz)
    try:
        log = simulate(
            replace(plan, command=command),
            progress=False,
            record_html=False,
            fit_check=False,
            fixed_command=True,
        ).log
    except SimulationFailure as e:
        return {**row, "failure": str(e).split(";")[0]}
    t, fz, fz_cmd = (np.asarray(log[c]) for c in ("t", "fz", "fz_cmd"))
    window = t >= t_sine + SETTLE_S
    cmd, _ = sinusoid_fit(t[window], fz_cmd[window], frequency_hz)
    meas, fit = sinusoid_fit(t[window], fz[window], frequency_hz)
    h = meas / cmd
    return {
        **row,
        "gain": float(abs(h)),
        "phase_deg": float(np.degrees(np.angle(h))),
        "fit": fit,
        "commanded_amplitude_n": float(abs(cmd)),
        "failure": None,
    }


def bode_figure(rows: list[dict], path: Path) -> None:
    from matplotlib import colormaps

    from hcvae_common.figures import new_figure, save_figure

    fig, (ax_g, ax_p) = new_figure(2, 1, figsize=(9, 9), sharex=True)
    cases = list(dict.fromkeys(r["case"] for r in rows))
    gains = list(dict.fromkeys(r["gain_rule"] for r in rows))
    colors = colormaps["tab10"]
    for i, case in enumerate(cases):
        for j, gain in enumerate(gains):
            pts = [
                r
                for r in rows
                if r["case"] == case
                and r["gain_rule"] == gain
                and not r["failure"]
                and r["fit"] >= MIN_FIT
            ]
            if not pts:
                continue
            f = [r["frequency_hz"] for r in pts]
            style = dict(color=colors(i % 10), ls=("-", "--", ":", "-.")[j % 4], marker="o", ms=3)
            gain_db = [20 * np.log10(r["gain"]) for r in pts]
            ax_g.semilogx(f, gain_db, label=f"{case}, Kf {pts[0]['kf_z']:.2g}", **style)
            ax_p.semilogx(f, [r["phase_deg"] for r in pts], **style)
    for ax in (ax_g, ax_p):
        ax.grid(True, which="both", alpha=0.3)
        for f0 in (6.0, 1.5):  # the pen's and the grinder's touch
            ax.axvline(f0, color="grey", lw=0.8, ls=":")
    ax_g.axhline(0.0, color="k", lw=0.8)
    ax_g.set_ylabel("measured / commanded force [dB]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("force command frequency [Hz]")
    ax_p.legend(
        *ax_g.get_legend_handles_labels(),
        fontsize=7,
        ncol=3,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.18),
    )
    names = ("solid", "dashed", "dotted", "dash-dot")
    styles = ", ".join(
        f"{names[j % 4]}: " + _GAIN_NAMES.get(gain, f"Kf {gain}") for j, gain in enumerate(gains)
    )
    ax_g.set_title(f"Normal force against a sinusoidal force command ({styles})", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


_GAIN_NAMES = {"contact": "Kf from the contact stiffness", "table2": "Table II"}


def _gains(text: str) -> list[str]:
    items = [v.strip() for v in text.split(",") if v.strip()]
    for v in items:
        if v not in _GAIN_NAMES and not (_is_number(v) and float(v) > 0):
            raise argparse.ArgumentTypeError(
                f"{v!r}: each force gain is contact, table2 or a positive Kf_z"
            )
    if not items:
        raise argparse.ArgumentTypeError("no force gain given")
    return items


def _is_number(text: str) -> bool:
    try:
        return np.isfinite(float(text))
    except ValueError:
        return False


def _positive_floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a list of numbers: {text!r}") from None
    if not values or not all(np.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"the values must be positive: {text!r}")
    return values


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="bench/results/force_tracking.json")
    ap.add_argument("--figure", default="docs/figures/force_bode.png")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--gains", type=_gains, default=list(FORCE_GAINS))
    ap.add_argument("--frequencies", type=_positive_floats, default=list(FREQUENCIES_HZ))
    args = ap.parse_args(argv)
    cases = args.cases.split(",")
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        print(f"error: --cases: unknown {unknown}; known: {', '.join(CASES)}", file=sys.stderr)
        return 2
    gains, freqs = args.gains, args.frequencies
    letters = []
    for case in cases:
        for gain in gains:
            letters.append(r := letter(case, gain))
            t = r.get("force_tracking") or {}
            print(
                f"{case:20s} {gain:8s} Kf {r['kf_z']:<5.3g} letter: "
                + (
                    f"gain {t.get('gain', float('nan')):.2f} corr "
                    f"{t.get('correlation', float('nan')):.2f} lag "
                    f"{1e3 * t.get('lag_s', float('nan')):.0f} ms, force RMSE "
                    f"{r['force_rmse_n']:.3f} N, xy RMSE {1e3 * r['position_rmse_xy_m']:.3f} mm"
                    if not r["failure"]
                    else r["failure"]
                ),
                flush=True,
            )
    rows = []
    for case in cases:
        for gain in gains:
            for f in freqs:
                rows.append(one(case, gain, f))
                r = rows[-1]
                print(
                    f"{case:20s} {gain:8s} Kf {r['kf_z']:<5.3g} {f:5.1f} Hz: "
                    + (
                        f"gain {r['gain']:.2f} phase {r['phase_deg']:7.1f} deg fit {r['fit']:.2f}"
                        if not r["failure"]
                        else r["failure"]
                    ),
                    flush=True,
                )
    result = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_description(),
        "command": "bench/bench_force_tracking.py",
        "amplitude_of_mean_force": AMPLITUDE,
        "letters": letters,
        "rows": rows,
    }
    atomic_write_text(args.out, json.dumps(result, indent=1) + "\n")
    bode_figure(rows, Path(args.figure))
    print(f"-> {args.out}, {args.figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
