"""The movement-primitive baselines (model and diagram level): each fits and decodes
through the touch interface the hierarchy and the station use, their files load without
running code, and swapping the touch model leaves the diagram's ports unchanged."""

import numpy as np
import pytest

from drake_systems.plan import make_plan
from hcvae.baselines import (
    BaselineError,
    DMPTouch,
    ProMPTouch,
    baseline_filename,
    load_baseline,
)
from hcvae.decode import hierarchical_decode, latents_for_seed, stroke_pieces
from hcvae.generate import generate_letter
from hcvae.preprocess import touch_demos
from hcvae.recording import load_folder
from hcvae.registry import UnknownModelError, stroke_order_model, touch_model


@pytest.fixture(scope="module")
def demos(dataset):
    return touch_demos(load_folder(dataset / "touch" / "pen-short"))


@pytest.mark.parametrize("cls", [ProMPTouch, DMPTouch])
def test_each_baseline_fits_and_decodes_through_the_touch_interface(cls, demos, tmp_path):
    model = cls.fit(demos, name="pen-short", tool="pen")
    labels = np.array([[0.02, 0.0, 0.0], [0.0, -0.015, 0.05], [-0.012, 0.012, 0.0]])
    out = model.decode(labels)
    assert out.shape == (3, model.seq_len, 3)
    assert np.abs(out[:, 0]).max() < 1e-4  # offset trajectories start at 0 (eq. 4)
    assert np.abs(out[:, -1, :2] - labels[:, :2]).max() < 1e-3  # and end at the label
    # the touch's own motion survives: the pen hatches across the line
    across = np.abs(out[0, :, 1]).max()
    assert 0.5e-3 < across < 4e-3
    # seeded samples differ from each other and repeat with the seed
    z = latents_for_seed(3, touch=model, num_pieces=2).z_traj
    a, b = model.decode(labels[:2], z), model.decode(labels[:2], z)
    assert np.array_equal(a, b)
    assert not np.allclose(a[0], out[0], atol=1e-5)  # a sample is not the mean decode
    assert model.duration(0.02) > 0.2 and model.length_range_m[0] < model.length_range_m[1]
    # the hierarchy takes it like CVAE_traj
    points = stroke_order_model("A").decode()
    strokes = hierarchical_decode(points, model)
    assert len(strokes) == len(points)
    assert sum(s.pieces for s in strokes) == sum(stroke_pieces(points, model))
    # its file: plain data, loaded with weights_only, decoding the same
    path = tmp_path / baseline_filename("pen-short", model.method)
    model.save(path)
    again = load_baseline(path)
    assert type(again) is cls and again.tool == "pen" and again.path == str(path)
    assert np.allclose(again.decode(labels), out)


def test_baseline_files_are_refused_when_broken(tmp_path):
    path = tmp_path / "touch_x.promp.pt"
    path.write_bytes(b"not a zip")
    with pytest.raises(BaselineError, match="corrupt, truncated or unsafe"):
        load_baseline(path)
    with pytest.raises(BaselineError, match="no such baseline file"):
        load_baseline(tmp_path / "missing.pt")


def test_the_shipped_baselines_are_found_and_unknown_ones_are_named():
    for method in ("promp", "dmp"):
        model = touch_model("short", method=method)
        assert model.method == method and model.name == "pen-short" and model.tool == "pen"
        letter = generate_letter("W", "pen-short", touch_method=method)
        assert len(letter.strokes) == 4
    with pytest.raises(
        UnknownModelError, match="no promp touch 'nope'.*hcvae-train --method promp"
    ):
        touch_model("nope", method="promp")
    with pytest.raises(ValueError, match="unknown touch method 'gmm'"):
        touch_model("short", method="gmm")


def _ports(diagram):
    """Every subsystem's port names and sizes, and the connections between them."""
    systems = {}
    for system in diagram.GetSystems():
        name = system.get_name()
        if name.startswith("hcvae_station"):
            continue
        ins = [
            (system.get_input_port(i).get_name(), system.get_input_port(i).size())
            for i in range(system.num_input_ports())
        ]
        outs = [
            (system.get_output_port(i).get_name(), system.get_output_port(i).size())
            for i in range(system.num_output_ports())
        ]
        systems[name] = (type(system).__name__, ins, outs)
    connections = sorted(
        (
            out_sys.get_name(),
            out_sys.get_output_port(int(out_index)).get_name(),
            in_sys.get_name(),
            in_sys.get_input_port(int(in_index)).get_name(),
        )
        for (in_sys, in_index), (out_sys, out_index) in diagram.connection_map().items()
    )
    return systems, connections


def test_swapping_the_touch_model_leaves_the_diagram_unchanged():
    from drake_systems.diagram import build_diagram
    from drake_systems.scenario import Scenario
    from drake_systems.signals import Command, index

    built = {
        m: build_diagram(make_plan(Scenario(char="W", touch="short", touch_method=m)))
        for m in ("cvae", "promp", "dmp")
    }
    reference = _ports(built["cvae"][0])
    for method in ("promp", "dmp"):
        diagram, handles = built[method]
        assert _ports(diagram) == reference
        context = diagram.CreateDefaultContext()
        trajectory = handles.command_trajectory(context)
        strokes = trajectory.vector_values(np.arange(0, trajectory.end_time(), 0.01))[
            index(Command, "stroke")
        ]
        assert int(strokes.max()) == 3  # W's four strokes
        assert handles.touch.touch.method == method
