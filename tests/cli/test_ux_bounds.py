"""Per-beam columns against options, facet orientation, and simulate's silent cases."""

from __future__ import annotations

import json

import numpy as np

from tests.support.cli import run, stderr_lines
from tests.support.paths import MAPS

OFFICE = str(MAPS / "office.yaml")
POSE = "2.5,2.0,0.3"


def _simulated() -> str:
    res = run(["simulate", OFFICE, "--pose", POSE, "--sensors", "12"])
    assert res.exit_code == 0, res.stderr
    return res.stdout


def _sivia(scan: str, *extra: str):
    return run(
        ["sivia", OFFICE, "-", "--eps", "0.2", "--eps-theta", "10deg", "--max-boxes", "3000", *extra],
        input=scan,
    )


def test_range_error_given_but_overridden_by_the_file_is_a_warning():
    scan = _simulated()
    plain, widened = _sivia(scan), _sivia(scan, "--range-error", "50%")
    # The wrong answer reproduced: the option changes nothing ...
    assert (
        json.loads(plain.stdout)["stats"]["outer_volume"]
        == json.loads(widened.stdout)["stats"]["outer_volume"]
    )
    # ... and now says so, on stderr and in the summary.
    doc = json.loads(widened.stdout)
    assert any("--range-error is not used" in ln for ln in stderr_lines(widened))
    assert any("--range-error is not used" in w for w in doc["inputs"]["warnings"])
    assert not any("not used" in w for w in json.loads(plain.stdout)["inputs"]["warnings"])


def test_override_bounds_applies_the_options_to_every_beam():
    scan = _simulated()
    plain = json.loads(_sivia(scan).stdout)
    forced = _sivia(scan, "--range-error", "50%", "--beam-width", "40deg", "--override-bounds")
    assert forced.exit_code == 0
    assert "not used" not in forced.stderr
    assert json.loads(forced.stdout)["stats"]["outer_volume"] > plain["stats"]["outer_volume"]


def test_beam_width_applies_only_where_the_file_has_none():
    scan = "range,angle_deg,beam_width_deg\n2.0,0,10\n2.0,90,\n"
    res = _sivia(scan, "--beam-width", "30deg")
    assert any("--beam-width applies to 1 beam of 2" in ln for ln in stderr_lines(res))


def test_inside_out_map_is_warned_by_map_show_and_sivia(tmp_path):
    path = tmp_path / "inside-out.yaml"
    path.write_text("facets:\n  - [0, 0, 0, 3]\n  - [0, 3, 4, 3]\n  - [4, 3, 4, 0]\n  - [4, 0, 0, 0]\n")
    shown = run(["map", "show", str(path)])
    assert shown.exit_code == 0
    assert "faces away from free space" in shown.stderr
    assert json.loads(shown.stdout)["warnings"]
    for name in ("office.yaml", "hall.yaml", "two-corridors.yaml"):
        assert "free space" not in run(["map", "show", str(MAPS / name)]).stderr


def test_one_facet_facing_no_free_space_is_named(tmp_path):
    path = tmp_path / "one-bad.yaml"
    # A room listed counter-clockwise, but its third wall listed the other way round.
    path.write_text("facets:\n  - [0, 0, 4, 0]\n  - [4, 0, 4, 3]\n  - [0, 3, 4, 3]\n  - [0, 3, 0, 0]\n")
    res = run(["map", "show", str(path)])
    assert "1 facet faces no free space (facets[2])" in res.stderr


def test_simulate_and_sivia_agree_on_a_one_sided_obstacle(tmp_path):
    # A pillar listed counter-clockwise reflects into itself: simulate used to range it from outside
    # and sivia then found nothing. Now simulate sees what sivia sees, and the truth is covered.
    path = tmp_path / "pillar.yaml"
    path.write_text(
        "free_space:\n  - [[0, 0], [4, 0], [4, 3], [0, 3]]\n"
        "facets:\n  - [1, 1, 2, 1]\n  - [2, 1, 2, 2]\n  - [2, 2, 1, 2]\n  - [1, 2, 1, 1]\n"
    )
    sim = run(["simulate", str(path), "--pose", "3,1.5,0", "--sensors", "8", "--range-error", "2%"])
    assert sim.exit_code == 0
    res = run(
        ["sivia", str(path), "-", "--eps", "0.1", "--eps-theta", "5deg", "--truth", "3,1.5,0"],
        input=sim.stdout,
    )
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["truth"]["in_outer_approximation"] is True


def test_exit_1_mentions_facet_orientation():
    res = _sivia("range,angle_deg\n0.01,0\n0.01,90\n0.01,180\n0.01,270\n")
    assert res.exit_code == 1
    assert "orientation" in res.stderr


def test_simulate_warns_about_a_pose_outside_the_map_or_in_an_obstacle(tmp_path):
    outside = run(["simulate", OFFICE, "--pose", "50,50,0", "--sensors", "4"])
    assert "outside the map" in outside.stderr
    path = tmp_path / "pillar.yaml"
    path.write_text(
        "free_space:\n  - exterior: [[0, 0], [4, 0], [4, 3], [0, 3]]\n"
        "    holes: [[[1, 1], [2, 1], [2, 2], [1, 2]]]\n"
    )
    inside = run(["simulate", str(path), "--pose", "1.5,1.5,0", "--sensors", "4"])
    assert "not in free space" in inside.stderr
    free = run(["simulate", str(path), "--pose", "3,1.5,0", "--sensors", "4"])
    assert free.stderr == ""


def test_simulate_warns_about_bearing_options_without_bearings():
    res = run(["simulate", OFFICE, "--pose", POSE, "--sensors", "4", "--sigma", "2deg", "--fov", "90deg"])
    assert res.exit_code == 0
    assert "--sigma is not used" in res.stderr and "--fov is not used" in res.stderr


def test_simulated_ranges_respect_facet_orientation():
    # Independent check of the rule with a single one-sided wall: seen from its back it does not answer.
    from localizer.simulate.ranges import sonar_ring, true_ranges

    wall = np.array([[1.0, -1.0, 1.0, 1.0]])  # reflects towards x < 1
    front = true_ranges(wall, sonar_ring(1), (0.0, 0.0, 0.0))
    back = true_ranges(wall, sonar_ring(1), (2.0, 0.0, np.pi))
    assert front.tolist() == [1.0] and back.tolist() == [np.inf]


def test_pillar_listed_the_wrong_way_is_named(tmp_path):
    # Counter-clockwise, a pillar reflects into itself; seen from the room it shows its back.
    path = tmp_path / "pillar.yaml"
    path.write_text(
        "free_space:\n  - [[0, 0], [4, 0], [4, 3], [0, 3]]\n"
        "facets:\n  - [1, 1, 2, 1]\n  - [2, 1, 2, 2]\n  - [2, 2, 1, 2]\n  - [1, 2, 1, 1]\n"
    )
    res = run(["map", "show", str(path)])
    assert "4 facets face no free space (facets[0], facets[1], facets[2] and 1 more)" in res.stderr
