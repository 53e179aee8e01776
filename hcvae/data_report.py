"""The data report: what training will see in a folder of recordings, and where the data
does not fit the method.

The method assumes (Sec. II of the paper):
- a letter is written in M strokes, the pen lifted between them, M the same in every
  recording of the letter (a curved or cornered stroke is split into lines,
  `hcvae.strokes`);
- a touch is one straight line drawn with a small reciprocating motion about it, at a
  force the tool can press with.

`inspect_model` measures each file against that and returns a `ModelReport`: per file,
the contact segments, their line lengths, straightness, the touch's amplitudes across
and along its line and its cycles, the force levels and the sample period. Where the data
does not fit it warns; where training cannot work at all it gives errors.
`hcvae.pipeline.train_models` runs the same checks before training, and trains on the
recordings the report calls usable.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hcvae.preprocess import (
    CONTACT_THRESHOLD_N,
    XYF,
    contact_segments,
    count_cycles,
    letter_lines,
    offset_to_start,
    resample,
)
from hcvae.recording import Recording, load_folder
from hcvae.tool import tool_spec

# A touch's longest segment is "a line" when no sample strays further from its chord
# than this fraction of the chord's length. Any circle strays at least 0.5 (its radius
# from its diameter); the demonstrator's touches stray up to ~0.2 (the grinder's
# reciprocation overshooting a short line's ends), and their decoded strokes up to 0.2
# of the letters' strokes (docs/BENCHMARKS.md). `hcvae_app.fit` applies the same rule to
# the decoded command.
LINE_DEVIATION_LIMIT = 0.35
MIN_LINE_M = 1e-3  # shorter chords are no line
COARSE_PERIOD_S = 0.02
MIN_SEGMENT_SAMPLES = 20


def _chord_frame(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    chord = xy[-1] - xy[0]
    length = float(np.linalg.norm(chord))
    d = chord / length if length > 1e-12 else np.array([1.0, 0.0])
    return d, np.array([-d[1], d[0]]), length


def segment_stats(rec: Recording, segment: slice) -> dict:
    """A contact segment's line: its chord [m], path length, the furthest a sample
    strays from the chord (as a fraction of it), the half peak-to-peak amplitudes across
    the line and along it (about the smooth progress), the back-and-forth cycles, the
    force [N] and the duration [s]."""
    t = rec.t[segment] - rec.t[segment.start]
    xyf = rec.data[segment][:, XYF]
    xy = xyf[:, :2] - xyf[0, :2]
    d, normal, length = _chord_frame(xy)
    along, across = xy @ d, xy @ normal
    # the distance of each sample from the chord segment (not the infinite line)
    beyond = np.clip(along, 0.0, length)
    stray = float(np.max(np.hypot(along - beyond, across)))
    out = {
        "start_s": float(rec.t[segment.start] - rec.t[0]),
        "duration_s": float(t[-1]),
        "samples": int(segment.stop - segment.start),
        "chord_m": length,
        "path_m": float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))),
        "stray_m": stray,
        "stray_ratio": stray / length if length > 1e-12 else float("inf"),
        "across_m": float(np.ptp(across) / 2),
        "force_mean_n": float(np.mean(xyf[:, 2])),
        "force_max_n": float(np.max(xyf[:, 2])),
    }
    if len(t) >= 4 and t[-1] > 0:
        traj = offset_to_start(resample(t, xyf, 100))
        tau = np.linspace(0, 1, len(traj))
        s = traj[:, :2] @ d
        out["along_m"] = float(np.ptp(s - np.polyval(np.polyfit(tau, s, 3), tau)) / 2)
        out["cycles"] = count_cycles(traj) if length > MIN_LINE_M else 0
    else:
        out["along_m"], out["cycles"] = 0.0, 0
    return out


@dataclass
class FileReport:
    source: str
    period_s: float
    samples: int
    segments: list[dict]
    problems: list[str] = field(default_factory=list)  # why the file is not used

    @property
    def usable(self) -> bool:
        return not self.problems


@dataclass
class ModelReport:
    """The report of one model's folder.

    Attributes:
        group: "letters" or "touch".
        stroke_count: (letters) the most common number of strokes, the one trained on.
        lines_per_stroke: (letters) the lines each of those strokes is split into.
        usable: the files that training uses.
        warnings: where the data does not fit the method; training goes on.
        errors: why training cannot work; training stops.
    """

    group: str
    name: str
    tool: str | None
    files: list[FileReport]
    stroke_count: int | None = None
    lines_per_stroke: list[int] | None = None
    warnings: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)

    @property
    def usable(self) -> list[str]:
        return [f.source for f in self.files if f.usable]

    def to_dict(self) -> dict:
        d = asdict(self)
        d["usable"] = self.usable
        return d

    def summary(self) -> dict:
        """The usable data in a few numbers, kept in the checkpoint's provenance: the
        lines' chords, how far they stray from them, amplitudes, cycles and force."""
        usable = [f for f in self.files if f.usable]
        if self.group == "touch":  # a touch file's line is its longest segment
            segs = [max(f.segments, key=lambda s: s["samples"]) for f in usable]
        else:
            segs = [s for f in usable for s in f.segments]
        if not segs:
            return {}

        def stat(key, fn):
            return float(fn([s[key] for s in segs]))

        return {
            "recordings": len(self.usable),
            "chord_m": [stat("chord_m", np.min), stat("chord_m", np.max)],
            "stray_m_max": stat("stray_m", np.max),
            "stray_ratio_max": stat("stray_ratio", np.max),
            "across_m_max": stat("across_m", np.max),
            "along_m_max": stat("along_m", np.max),
            "cycles_median": stat("cycles", np.median),
            "force_max_n": stat("force_max_n", np.max),
            "warnings": list(self.warnings),
        }


def _name(path: str) -> str:
    return Path(path).name


def inspect_model(
    group: str, name: str, recordings: list[Recording], tool: str | None = None
) -> ModelReport:
    """Measures one model's recordings against what the method assumes (module doc).

    Args:
        group: "letters" (a stroke-order model, written with the pen) or "touch".
        tool: the touch's tool, for its force range (None: not checked).
    """
    if group not in ("letters", "touch"):
        raise ValueError(f"unknown group {group!r}; expected letters or touch")
    files = []
    for rec in recordings:
        segments = contact_segments(rec)
        report = FileReport(
            source=rec.source,
            period_s=rec.period,
            samples=len(rec.data),
            segments=[segment_stats(rec, s) for s in segments],
        )
        if not segments:
            report.problems.append(f"no contact (fz never reaches {CONTACT_THRESHOLD_N} N)")
        files.append(report)
    report = ModelReport(group=group, name=name, tool=tool, files=files)
    if group == "letters":
        _check_letter(report, recordings)
    else:
        _check_touch(report)
    for f in files:
        if f.period_s > COARSE_PERIOD_S:
            report.warnings.append(
                f"{_name(f.source)}: sample period {f.period_s * 1e3:.0f} ms is coarse for "
                f"a touch's cycles (the paper records at 8 ms)"
            )
    no_contact = [_name(f.source) for f in files if f.segments == []]
    if no_contact:
        report.warnings.append(f"not used, no contact: {', '.join(no_contact)}")
    if not report.usable and not report.errors:
        report.errors.append(f"{group} '{name}': no usable recording")
    return report


def _check_letter(report: ModelReport, recordings: list[Recording]) -> None:
    counts = Counter(len(f.segments) for f in report.files if f.segments)
    if not counts:
        return
    m = max(sorted(counts), key=lambda c: counts[c])  # the most common, the fewest on a tie
    report.stroke_count = m
    odd = [f for f in report.files if f.segments and len(f.segments) != m]
    for f in odd:
        f.problems.append(f"{len(f.segments)} strokes where most recordings have {m}")
    if odd:
        report.warnings.append(
            f"stroke counts vary: {dict(sorted(counts.items()))}; training uses the "
            f"{len(report.files) - len(odd)} recording(s) with {m} and leaves out "
            + ", ".join(f"{_name(f.source)} ({len(f.segments)})" for f in odd)
        )
    usable = [f for f in report.files if f.usable]
    if len(usable) < 2:
        report.errors.append(
            f"letter '{report.name}': {len(usable)} usable recording(s); a stroke-order "
            "model needs at least 2 with the same number of strokes"
        )
    if len(usable) >= 2:
        by_source = {r.source: r for r in recordings}
        lines = letter_lines([by_source[f.source] for f in usable])
        report.lines_per_stroke = list(lines.lines_per_stroke)
        if lines.differing:
            report.warnings.append(
                f"{len(lines.differing)} recording(s) turn other corners than most "
                f"({', '.join(_name(s) for s in lines.differing)}): their via points are "
                f"placed where the others' are (lines per stroke: {report.lines_per_stroke})"
            )
    _check_force(report, usable, "pen")


def _check_touch(report: ModelReport) -> None:
    usable = [f for f in report.files if f.usable]
    if not usable:
        return
    lines = [max(f.segments, key=lambda s: s["samples"]) for f in usable]
    short = [f for f, s in zip(usable, lines, strict=True) if s["chord_m"] < MIN_LINE_M]
    for f in short:
        f.problems.append(f"its longest contact segment has a chord under {MIN_LINE_M * 1e3:g} mm")
    if len(short) == len(usable):
        report.errors.append(
            f"touch '{report.name}': no recording draws a line (every chord under "
            f"{MIN_LINE_M * 1e3:g} mm); CVAE_traj is conditioned on a line's end point"
        )
        return
    not_lines = [
        (f, s)
        for f, s in zip(usable, lines, strict=True)
        if s["stray_ratio"] > LINE_DEVIATION_LIMIT
    ]
    if not_lines:
        f, s = max(not_lines, key=lambda c: c[1]["stray_ratio"])
        report.warnings.append(
            f"{len(not_lines)} of {len(usable)} recordings are not a line drawn with a touch: "
            f"the motion strays up to {s['stray_m'] * 1e3:.1f} mm from a "
            f"{s['chord_m'] * 1e3:.1f} mm chord ({_name(f.source)}); the touch model will "
            "draw that motion around every stroke"
        )
    short_segments = [
        f for f, s in zip(usable, lines, strict=True) if s["samples"] < MIN_SEGMENT_SAMPLES
    ]
    if short_segments:
        report.warnings.append(
            f"{len(short_segments)} line(s) have fewer than {MIN_SEGMENT_SAMPLES} samples, "
            "too few to resolve a touch"
        )
    if all(s["cycles"] == 0 for s in lines):
        report.warnings.append(
            "no back-and-forth motion found in any line: the touch will draw plain lines"
        )
    if report.tool is not None:
        _check_force(report, usable, report.tool)


def _check_force(report: ModelReport, usable: list[FileReport], tool: str) -> None:
    lo, hi = tool_spec(tool).force_range_n
    peak = max((s["force_max_n"] for f in usable for s in f.segments), default=0.0)
    if peak > hi:
        report.warnings.append(
            f"forces up to {peak:.1f} N exceed the {tool}'s range ({lo:g} to {hi:g} N); "
            "a run refuses to press harder than that"
        )


def summary_rows(report: ModelReport) -> list[str]:
    """A text table of the report, one line per file."""
    rows = []
    for f in report.files:
        seg = f.segments
        if report.group == "letters":
            lengths = "/".join(f"{s['chord_m'] * 1e3:.0f}" for s in seg)
            detail = f"{len(seg)} strokes, lengths {lengths or '-'} mm"
        elif seg:
            s = max(seg, key=lambda s: s["samples"])
            detail = (
                f"line {s['chord_m'] * 1e3:.1f} mm, across +-{s['across_m'] * 1e3:.2f} mm, "
                f"along +-{s['along_m'] * 1e3:.2f} mm, {s['cycles']} cycles, "
                f"strays {s['stray_ratio']:.0%}"
            )
        else:
            detail = "no contact"
        force = (
            f"force {np.mean([s['force_mean_n'] for s in seg]):.2f} N mean, "
            f"{max(s['force_max_n'] for s in seg):.2f} max"
            if seg
            else ""
        )
        mark = "" if f.usable else "  [not used: " + "; ".join(f.problems) + "]"
        rows.append(
            f"  {_name(f.source)}: {f.period_s * 1e3:.1f} ms, {len(seg)} segment(s); {detail}; {force}{mark}"
        )
    return rows


def inspect_folder(
    group: str, name: str, folder: str | os.PathLike, tool: str | None = None
) -> tuple[ModelReport, list[Recording]]:
    """`inspect_model` of every recording in `folder` (`load_folder` checks them)."""
    recordings = load_folder(folder)
    return inspect_model(group, name, recordings, tool), recordings
