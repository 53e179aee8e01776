"""The studio's server without a browser: its form's checks and its requests
(tests/test_browser.py drives the page itself)."""

from __future__ import annotations

import json
import urllib.error
import urllib.request

import pytest

from hcvae_app.studio import Studio, choices, scenario_of_form


def test_the_form_makes_the_scenario_or_refuses_in_one_line():
    s = scenario_of_form({"text": "hi", "touch": "pen-short", "height_offset_mm": "1.5",
                          "seed": "3", "force_control": False, "tool": ""})  # fmt: skip
    assert s.text == "HI" and s.touch == "pen-short" and s.height_offset_mm == 1.5
    assert s.seed == 3 and s.force_control is False and s.tool is None
    assert scenario_of_form({"text": "a"}).char == "A"
    for form, words in [
        ({"text": ""}, "text"),
        ({"text": "A", "height_offset_mm": "abc"}, "height_offset_mm"),
        ({"text": "A", "seed": "1.5"}, "seed"),
        ({"text": "A", "height_offset_mm": "50"}, "height_offset_mm"),
    ]:
        with pytest.raises(ValueError, match=words) as e:
            scenario_of_form(form)
        assert "\n" not in str(e.value)


def test_the_choices_are_what_the_project_ships():
    c = choices()
    assert "pen-short" in c["touch"] and "grinding-short" in c["touch"]
    assert c["touch_method"][0] == "cvae" and "arm6" in c["arm"] and "plate" in c["surface"]


def _request(url, data=None):
    request = urllib.request.Request(url, data=None if data is None else json.dumps(data).encode())
    try:
        with urllib.request.urlopen(request, timeout=10) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def test_the_server_answers_the_page_and_takes_one_run_at_a_time(tmp_path):
    studio = Studio(port=0, out_dir=tmp_path / "runs")
    studio.start()
    try:
        base = studio.url
        code, page = _request(base)
        assert code == 200 and b'id="run"' in page and studio.meshcat_url.encode() in page
        code, body = _request(base + "choices")
        assert code == 200 and json.loads(body) == choices()
        code, body = _request(base + "run", {"text": "A", "height_offset_mm": "x"})
        assert code == 400 and "height_offset_mm" in json.loads(body)["error"]
        assert json.loads(_request(base + "status")[1])["state"] == "idle"  # nothing changed
        code, _ = _request(base + "run", {"text": "I", "touch": "pen-short"})
        assert code == 202
        code, body = _request(base + "run", {"text": "A"})
        assert code == 409 and "a run is going" in json.loads(body)["error"]
        status = json.loads(_request(base + "status")[1])
        assert status["state"] == "planning" and status["label"] == "I"
        assert _request(base + "files/../../etc/passwd")[0] == 404
        assert _request(base + "files/plate.png")[0] == 404  # no run has ended
    finally:
        studio.close()
