"""Drawings (hcvae.drawing): SVG in, paths on a surface, their order, fit and lines, at
the model level; the plan and the CLI of a drawing run; the measures of its marks."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest

from hcvae.drawing import (
    DEFAULT_SIZE_M,
    SVG_PX_M,
    TOLERANCE_M,
    DrawingError,
    RawPath,
    fit_drawing,
    hatch,
    order_strokes,
    pen_up_travel,
    polylines_as_paths,
    read_path_file,
    read_svg,
)
from hcvae.strokes import arc_length
from hcvae_app.marks import distance_to_segment

HALF = np.array([0.088, 0.088])  # the shipped plate's drawing area, less its margin

# one of each kind the reader must take: a line, a cubic and a quadratic Bézier, an
# elliptical arc, shapes under a group's transform, and a compound path (a ring)
SVG = """<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="50mm" viewBox="0 0 100 50">
  <path id="line" d="M 0 0 L 30 0"/>
  <path id="cubic" d="M 0 10 C 10 0 20 20 30 10"/>
  <path id="quad" d="M 0 20 Q 15 10 30 20"/>
  <path id="arc" d="M 40 25 A 10 10 0 0 1 60 25"/>
  <g transform="translate(70 5) scale(2)">
    <rect id="box" x="0" y="0" width="5" height="4"/>
  </g>
  <path id="ring" d="M 80 40 a 8 8 0 1 0 16 0 a 8 8 0 1 0 -16 0 Z
                     M 84 40 a 4 4 0 1 0 8 0 a 4 4 0 1 0 -8 0 Z"/>
  <text x="1" y="45">not drawn</text>
</svg>
"""


@pytest.fixture
def svg_file(tmp_path):
    path = tmp_path / "kinds.svg"
    path.write_text(SVG)
    return path


def _by_name(paths):
    out = {}
    for p in paths:
        out.setdefault(p.name, []).append(p)
    return out


def test_svg_paths_follow_every_kind_of_segment(svg_file):
    paths, info = read_svg(svg_file)
    named = _by_name(paths)
    assert set(named) == {"line", "cubic", "quad", "arc", "box", "ring"}
    assert info["skipped"] == {"text": 1}
    mm = 1e-3 / SVG_PX_M  # svgelements' px per user unit (1 mm here), y flipped
    assert info["scale_m"] == pytest.approx(SVG_PX_M)

    def uv(name, part=0):
        return named[name][part].points / mm * [1, -1]  # back to the file's user units

    line = uv("line")
    assert np.allclose(line[[0, -1]], [[0, 0], [30, 0]], atol=1e-3)
    # the cubic Bézier's points lie on B(t) = (1-t)^3 P0 + 3(1-t)^2 t P1 + 3(1-t) t^2 P2 + t^3 P3
    t = np.linspace(0, 1, 2001)[:, None]
    P = np.array([[0, 10], [10, 0], [20, 20], [30, 10]], dtype=float)
    bezier = (
        (1 - t) ** 3 * P[0] + 3 * (1 - t) ** 2 * t * P[1] + 3 * (1 - t) * t**2 * P[2] + t**3 * P[3]
    )
    gap = np.min(np.linalg.norm(uv("cubic")[:, None] - bezier[None], axis=2), axis=1)
    assert gap.max() < 0.02 and len(uv("cubic")) > 50  # flattened, not cut to its chord
    Q = np.array([[0, 20], [15, 10], [30, 20]], dtype=float)
    quad = (1 - t) ** 2 * Q[0] + 2 * (1 - t) * t * Q[1] + t**2 * Q[2]
    gap = np.min(np.linalg.norm(uv("quad")[:, None] - quad[None], axis=2), axis=1)
    assert gap.max() < 0.02
    # the arc: a half circle of radius 10 about (50, 25), through the top (y down: y < 25)
    arc = uv("arc")
    assert np.allclose(np.linalg.norm(arc - [50, 25], axis=1), 10, atol=0.01)
    assert arc[:, 1].min() == pytest.approx(15, abs=0.01)
    # the group's transform: translate(70 5) scale(2) of a 5 x 4 box
    box = uv("box")
    assert named["box"][0].closed
    assert box.min(axis=0) == pytest.approx([70, 5], abs=1e-3)
    assert box.max(axis=0) == pytest.approx([80, 13], abs=1e-3)
    # the compound path: its two subpaths, one name, parts 0 and 1, both closed
    ring = named["ring"]
    assert [r.part for r in ring] == [0, 1] and all(r.closed for r in ring)
    radii = [np.linalg.norm(uv("ring", k) - [88, 40], axis=1) for k in (0, 1)]
    assert np.allclose(radii[0], 8, atol=0.02) and np.allclose(radii[1], 4, atol=0.02)


@pytest.mark.parametrize(
    "text, why",
    [
        ('<svg xmlns="http://www.w3.org/2000/svg"/>', "no path to draw"),
        ('<svg xmlns="http://www.w3.org/2000/svg"><text>hi</text></svg>', "only 1 text"),
        ("<svg", "not a readable SVG"),
    ],
)
def test_an_svg_with_nothing_to_draw_is_refused(tmp_path, text, why):
    path = tmp_path / "empty.svg"
    path.write_text(text)
    with pytest.raises(DrawingError, match=why):
        read_svg(path)


def test_fit_keeps_the_aspect_centres_and_sizes(svg_file):
    paths, info = read_svg(svg_file)
    asked = fit_drawing(paths, source="kinds.svg", half_extent_m=HALF, size_m=0.03)
    assert asked.size_from == "asked"
    assert asked.size_m[1] == pytest.approx(0.03, rel=1e-6)
    pts = np.vstack([s.path for s in asked.strokes])
    assert (pts.min(axis=0) + pts.max(axis=0)) / 2 == pytest.approx([0, 0], abs=1e-9)
    raw = np.vstack([p.points for p in paths])
    aspect = np.ptp(raw[:, 0]) / np.ptp(raw[:, 1])
    assert asked.size_m[0] / asked.size_m[1] == pytest.approx(aspect, rel=1e-6)
    # its own size (the file is in mm) where it fits; else the largest that fits
    own = fit_drawing(paths, source="x", half_extent_m=HALF, own_scale_m=info["scale_m"])
    assert own.size_from == "svg" and own.size_m[0] == pytest.approx(0.096, rel=1e-3)
    small = np.array([0.03, 0.03])
    fitted = fit_drawing(paths, source="x", half_extent_m=small, own_scale_m=info["scale_m"])
    assert fitted.size_from == "fit" and fitted.size_m[0] == pytest.approx(0.06, rel=1e-6)
    free = fit_drawing(paths, source="x", half_extent_m=HALF)
    assert free.size_m[1] <= DEFAULT_SIZE_M * (1 + 1e-9)
    # a document sized in px (or not at all) has no size of its own to keep
    unsized = svg_file.with_name("px.svg")
    unsized.write_text(SVG.replace('width="100mm" height="50mm"', 'width="100" height="50"'))
    assert read_svg(unsized)[1]["scale_m"] is None


def test_a_drawing_too_large_gets_the_size_that_fits(svg_file):
    paths, _ = read_svg(svg_file)
    with pytest.raises(DrawingError, match=r"fits at up to ([0-9.]+) mm \(--size-mm\)") as e:
        fit_drawing(paths, source="kinds.svg", half_extent_m=HALF, size_m=0.2)
    size = float(re.search(r"fits at up to ([0-9.]+) mm", str(e.value)).group(1)) * 1e-3
    fits = fit_drawing(paths, source="kinds.svg", half_extent_m=HALF, size_m=size)
    assert np.all(np.abs(np.vstack([s.path for s in fits.strokes])) <= HALF + 1e-9)
    assert np.abs(np.vstack([s.path for s in fits.strokes])).max() > HALF[0] - 2e-4  # the largest
    with pytest.raises(DrawingError):
        fit_drawing(paths, source="kinds.svg", half_extent_m=HALF, size_m=size + 2e-4)


def test_lines_stay_within_the_tolerance_of_their_path(svg_file):
    paths, _ = read_svg(svg_file)
    d = fit_drawing(paths, source="kinds.svg", half_extent_m=HALF, size_m=0.06)
    for s in d.strokes:
        gap = np.min(
            [distance_to_segment(s.path, a, b) for a, b in zip(s.via[:-1], s.via[1:], strict=True)],
            axis=0,
        )
        assert gap.max() <= TOLERANCE_M * 1.05, s.name
        assert np.allclose(s.via[[0, -1]], s.path[[0, -1]])
    points = d.stroke_points(0.3)
    assert points.shape == (sum(d.lines_per_stroke), 6)
    assert np.all(points[:, [2, 5]] == 0.3)
    # every path named, each stroke's path index pointing at its name
    assert set(d.names) == {"line", "cubic", "quad", "arc", "box", "ring"}
    assert [d.names[i] for i in d.path_of_stroke] == [s.name for s in d.strokes]


def test_the_order_is_vpypes_greedy_line_sort():
    """Against vpype's own LineIndex, the greedy nearest-end search its linesort runs."""
    vp = pytest.importorskip("vpype")
    rng = np.random.default_rng(3)
    paths = [
        np.cumsum(rng.normal(0, 1, (rng.integers(2, 6), 2)), axis=0) + rng.uniform(-30, 30, 2)
        for _ in range(40)
    ]
    order, flipped = order_strokes(paths)
    ours = [paths[k][::-1] if f else paths[k] for k, f in zip(order, flipped, strict=True)]
    # vpype's linesort: from the first line, the nearest end of the lines left
    lines = [p[:, 0] + 1j * p[:, 1] for p in paths]
    index = vp.LineIndex(lines[1:], reverse=True)
    theirs = [lines[0]]
    while len(index) > 0:
        k, reverse = index.find_nearest(theirs[-1][-1])
        line = index.pop(k)
        theirs.append(line[::-1] if reverse else line)
    theirs = [np.c_[line.real, line.imag] for line in theirs]
    assert pen_up_travel(ours) == pytest.approx(pen_up_travel(theirs), rel=1e-9)
    assert pen_up_travel(ours) < 0.5 * pen_up_travel(paths)
    assert sorted(order) == list(range(40))


def test_hatching_fills_a_region_and_leaves_its_hole():
    square = np.array([[0, 0], [0.02, 0], [0.02, 0.01], [0, 0.01]], dtype=float)
    lines = hatch([square], 0.002)
    assert len(lines) == 5  # across its 10 mm side, 2 mm apart
    for line in lines:
        assert np.all((line >= -1e-12) & (line <= [0.02 + 1e-12, 0.01 + 1e-12]))
        assert arc_length(line)[-1] == pytest.approx(0.02)
    # the ends alternate: each line starts where the one before ended
    assert np.linalg.norm(lines[1][0] - lines[0][-1]) < np.linalg.norm(lines[1][-1] - lines[0][-1])
    theta = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    outer, inner = (
        np.c_[np.cos(theta), np.sin(theta)] * 0.01,
        np.c_[np.cos(theta), np.sin(theta)] * 0.004,
    )
    ring = hatch([outer, inner], 0.002)
    middle = [
        ln for ln in ring if np.allclose(np.abs(ln @ np.array([0, 1.0])).max(), 0, atol=1.1e-3)
    ]
    assert middle and all(arc_length(ln)[-1] < 0.0061 for ln in middle)  # cut by the hole
    assert all(np.min(np.linalg.norm(ln, axis=1)) >= 0.004 - 1e-4 for ln in ring)


def test_path_files(tmp_path):
    f = tmp_path / "seam.csv"
    f.write_text("u,v\n# a seam and an edge\n0,0\n0.01,0\n\n0,0.01\n0.01, 0.02\n0.02 0.01\n")
    blocks = read_path_file(f)
    assert [b.shape for b in blocks] == [(2, 2), (3, 2)]
    paths = polylines_as_paths(blocks)
    assert [p.name for p in paths] == ["path1", "path2"]
    d = fit_drawing(paths, source=str(f), half_extent_m=HALF, units_m=1.0)
    assert d.size_from == "file"  # its own coordinates: neither scaled nor centred
    assert np.allclose(np.vstack([s.path for s in d.strokes]).max(axis=0), [0.02, 0.02])
    closed = polylines_as_paths([np.array([[0, 0], [0.02, 0], [0.02, 0.02], [0, 0]], dtype=float)])
    assert closed[0].closed
    hatched = fit_drawing(closed, source="x", half_extent_m=HALF, units_m=1.0, hatch_m=0.004)
    assert len(hatched.strokes) > 3 and {s.name for s in hatched.strokes} == {"path1"}
    with pytest.raises(DrawingError, match="past its drawing area"):
        fit_drawing(
            polylines_as_paths([np.array([[0, 0], [0.2, 0]])]),
            source="x",
            half_extent_m=HALF,
            units_m=1.0,
        )
    for text, why in [
        ("1,2,3,4\n", "4 values"),
        ("0,0\n0,0,0\n", "after rows of 2"),
        ("0,0\n0,x\n", "not numbers"),
        ("0,0\n", "no polyline of two points"),
    ]:
        f.write_text(text)
        with pytest.raises(DrawingError, match=why):
            read_path_file(f)


def test_dots_are_left_out_with_a_note():
    paths = [
        RawPath("big", 0, np.array([[0, 0], [10, 0.0]]), False),
        RawPath("dot", 0, np.array([[5, 5], [5.01, 5.0]]), False),
    ]
    d = fit_drawing(paths, source="x", half_extent_m=HALF, size_m=0.03)
    assert [s.name for s in d.strokes] == ["big"]
    assert any("dot" in n for n in d.notes)


def test_3d_points_are_projected_onto_a_cylinder_and_a_mesh(tmp_path):
    """Onto the surface along its normal, from the work piece's own frame; a point far
    from it is refused."""
    import trimesh

    from drake_systems.plan import load_drawing
    from drake_systems.scenario import Scenario
    from drake_systems.surfaces import make_surface

    r = 0.05
    theta = np.linspace(-0.4, 0.4, 9)
    u = np.linspace(-0.02, 0.02, 9)
    lift = 0.001  # a millimetre off the surface, as a CAD seam may be
    p_S = np.c_[u, (r + lift) * np.sin(theta), (r + lift) * np.cos(theta) - r]
    f = tmp_path / "seam.csv"
    np.savetxt(f, p_S, delimiter=",")
    cylinder = make_surface(f"cylinder:{r}")
    d = load_drawing(Scenario(path_on_surface=str(f), surface=f"cylinder:{r}"), cylinder, HALF)
    (stroke,) = d.strokes
    assert np.allclose(stroke.path, np.c_[u, r * theta], atol=1e-9)
    assert any("projected" in n for n in d.notes)
    np.savetxt(f, p_S + [0, 0, 0.01], delimiter=",")
    with pytest.raises(DrawingError, match="mm from the work piece's surface"):
        load_drawing(Scenario(path_on_surface=str(f), surface=f"cylinder:{r}"), cylinder, HALF)
    # a mesh: a sphere of radius 0.2 written in its own frame, its top 0.2 above it
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.2)
    obj = tmp_path / "dome.obj"
    sphere.export(obj)
    mesh = make_surface(f"mesh:{obj}")
    phi = np.linspace(-0.1, 0.1, 7)
    p_M = np.c_[0.2 * np.sin(phi), np.zeros(7), 0.2 * np.cos(phi)]
    np.savetxt(f, p_M, delimiter=",")
    d = load_drawing(Scenario(path_on_surface=str(f), surface=f"mesh:{obj}"), mesh, HALF)
    uvh = mesh.project(p_M)
    assert np.abs(uvh[:, 2]).max() < 2e-4  # the icosphere's facets
    assert np.allclose(d.strokes[0].path[:, 1], 0, atol=1e-4)
    assert np.ptp(d.strokes[0].path[:, 0]) == pytest.approx(2 * 0.2 * math.sin(0.1), rel=0.02)


def test_a_drawing_plan_and_its_diagram(svg_file):
    from drake_systems.diagram import build_diagram
    from drake_systems.plan import make_plan
    from drake_systems.scenario import Scenario
    from hcvae.decode import touch_force_rise
    from hcvae.tool import tool_spec

    plan = make_plan(Scenario(svg=str(svg_file), size_mm=30.0))
    assert plan.letters == () and plan.drawing is not None
    assert plan.scenario.label == "kinds"
    assert plan.stroke_points.shape == (sum(plan.drawing.lines_per_stroke), 6)
    # the line ends at the force that makes the touch press with the pen's along them
    end = tool_spec("pen").drawing_force_n - touch_force_rise(plan.touch)
    assert np.allclose(plan.stroke_points[:, [2, 5]], end)
    assert len(plan.glyph_of_line) == len(plan.stroke_points)
    summary = plan.summary()["drawing"]
    assert summary["paths"] == list(plan.drawing.names)
    assert [s["path"] for s in summary["strokes"]] == [s.name for s in plan.drawing.strokes]
    _, h = build_diagram(plan)
    context = h.stroke_order.CreateDefaultContext()
    assert np.allclose(h.stroke_order.stroke_points(context), plan.stroke_points)


def test_drawing_measures_of_marks():
    from drake_systems.signals import Mark, size
    from hcvae_app.metrics import DRAWING_TOLERANCE_M, drawing_measures

    paths = [RawPath("line", 0, np.array([[0, 0], [0.04, 0.0]]), False)]
    d = fit_drawing(paths, source="x", half_extent_m=HALF, units_m=1.0)
    x = np.linspace(0.0, 0.02, 400)  # marks along half the line, 1 mm off it
    marks = np.zeros((len(x), size(Mark)))
    marks[:, 0], marks[:, 1], marks[:, 3] = x, 0.001, 1.0
    m = drawing_measures(marks, d)
    assert m["precision"] == 1.0
    assert m["completeness"] == pytest.approx(0.5 + DRAWING_TOLERANCE_M / 0.04, abs=0.01)
    assert m["mark_to_path_m"] == pytest.approx(0.001, rel=1e-3)
    assert m["chamfer_m"] == pytest.approx((m["mark_to_path_m"] + m["path_to_mark_m"]) / 2)
    assert m["chamfer_ratio"] == pytest.approx(m["chamfer_m"] / 0.04)


def test_generate_decodes_an_svg_for_a_plotter(tmp_path, svg_file, capsys):
    """`hcvae-generate --svg` without a simulation: a plotter's file with one path per
    line drawn (the command's stroke), and the text it did not draw named."""
    from hcvae_app.commands.generate import main

    out = tmp_path / "touch.svg"
    args = ["--svg", str(svg_file), "--size-mm", "30", "--out", str(tmp_path / "d.png")]
    assert main([*args, "--svg-out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "note: 1 text element(s) not drawn" in printed
    d = fit_drawing(read_svg(svg_file)[0], source="x", half_extent_m=HALF, size_m=0.03)
    assert out.read_text().count("<path ") == sum(d.lines_per_stroke)


@pytest.mark.parametrize(
    "content, args, why",
    [
        ('<svg xmlns="http://www.w3.org/2000/svg"/>', [], "no path to draw"),
        (SVG, ["--size-mm", "500"], "fits at up to"),
        (SVG, ["--text", "HI"], "give one of text, svg"),
        (SVG, ["--force-n", "-1"], "must be positive"),
    ],
)
def test_cli_refuses_a_bad_drawing_in_one_line(tmp_path, capsys, content, args, why):
    from hcvae_app.commands.run_diagram import main

    path = tmp_path / "d.svg"
    path.write_text(content)
    out = tmp_path / "run"
    assert main(["--svg", str(path), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and why in err[0], err
    assert not out.exists()


SMALL_SVG = """<svg xmlns="http://www.w3.org/2000/svg" width="40mm" height="30mm" viewBox="0 0 40 30">
  <path id="wave" d="M 2 24 C 10 16 18 32 26 24 Q 32 18 38 24"/>
  <rect id="box" x="3" y="3" width="12" height="10"/>
  <circle id="sun" cx="30" cy="9" r="5"/>
</svg>
"""


@pytest.mark.slow
def test_an_svg_is_drawn_on_the_tilted_plate(tmp_path):
    """End to end through the CLI: the marks follow the SVG's paths, each path named in
    the log's strokes and the summary."""
    import json

    from hcvae_app.commands.run_diagram import main

    svg = tmp_path / "small.svg"
    svg.write_text(SMALL_SVG)
    out = tmp_path / "run"
    assert (
        main(
            [
                "--svg",
                str(svg),
                "--size-mm",
                "30",
                "--surface",
                "tilted:20",
                "--out",
                str(out),
                "--no-html",
            ]
        )
        == 0
    )
    s = json.loads((out / "summary.json").read_text())
    d, m = s["drawing"], s["drawing"]["measures"]
    assert s["completed"] and d["size_from"] == "asked" and d["size_mm"][1] == pytest.approx(30)
    assert set(d["paths"]) == {"wave", "box", "sun"}
    assert m["chamfer_m"] < 1.5e-3 and m["completeness"] > 0.95 and m["precision"] > 0.95
    # the pen presses with its drawing force along the lines, as the tool's spec says
    assert s["mean_force_n"] == pytest.approx(1.0, abs=0.25)
    header = (out / "log.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "log.csv", delimiter=",", skiprows=1)
    log = {name: table[:, i] for i, name in enumerate(header)}
    drawn = sorted({int(k) for k in log["stroke"] if k >= 0})  # the lines drawn
    assert drawn == list(range(sum(st["lines"] for st in d["strokes"])))
    for st in d["strokes"]:  # each line's glyph column is its path
        a, b = st["log_strokes"]
        on = (log["stroke"] >= a) & (log["stroke"] < b)
        assert set(log["glyph"][on].astype(int)) == {d["paths"].index(st["path"])}


@pytest.mark.slow
@pytest.mark.parametrize("surface", ["cylinder:0.05", "mesh"])
@pytest.mark.parametrize("following, max_force_rmse_n", [(True, 0.12), (False, 0.2)])
def test_a_seam_is_ground_along_the_surface_normal(tmp_path, surface, following, max_force_rmse_n):
    """3D points of a seam projected onto the work piece, ground with the grinding touch,
    as README grinds a seam (with surface following) and with the paper's law alone: the
    force along the normal tracks its reference and the wear follows the seam
    (bench_drawing holds the 0.1 N target on the cylinder with surface following)."""
    import trimesh

    from drake_systems.plan import make_plan
    from drake_systems.scenario import Scenario
    from hcvae_app.run import simulate

    x = np.linspace(-0.025, 0.025, 21)
    if surface == "mesh":
        sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.25)
        sphere.export(tmp_path / "dome.obj")
        surface = f"mesh:{tmp_path / 'dome.obj'}"
        phi = x / 0.25
        p = np.c_[0.25 * np.sin(phi), 0.01 * np.sin(np.pi * x / 0.05), 0.25 * np.cos(phi)]
    else:
        theta = 0.3 * np.sin(np.pi * x / 0.05)
        p = np.c_[x, 0.05 * np.sin(theta), 0.05 * np.cos(theta) - 0.05]
    seam = tmp_path / "seam.csv"
    np.savetxt(seam, p, delimiter=",")
    scenario = Scenario(path_on_surface=str(seam), surface=surface, touch="grinding-short")
    plan = make_plan(replace(scenario, surface_following=following))
    r = simulate(plan, progress=False, record_html=False)
    s, m = r.summary, r.summary["drawing"]["measures"]
    assert s["completed"] and s["contact_fraction"] > 0.95
    assert s["force_rmse_n"] < max_force_rmse_n
    assert s["mean_force_n"] == pytest.approx(3.5, abs=0.5)  # the grinder's drawing force
    assert m["chamfer_m"] < 1.5e-3 and m["completeness"] > 0.95
