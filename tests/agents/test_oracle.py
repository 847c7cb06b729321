"""The privileged oracle: the paper's roles (the hole toward +x/−y), and the direction mode for any set."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from stiffrl.agents.baselines import OraclePolicy, lateral_directions
from stiffrl.config import OracleConfig, TaskError, load_task

TASKS = Path(__file__).resolve().parents[2] / "tasks"

# hole direction (deg, from +x toward +y) → the action of peg-omni.yaml that slides that way
OMNI_EXPECTED = {
    0: "K2",
    45: "K1+x+y",
    90: "K3+y",
    135: "K1-x+y",
    180: "K2-x",
    225: "K1-x-y",
    270: "K3",
    315: "K1",
}


def _act(policy: OraclePolicy, hole_xy_mm: tuple[float, float], z_mm: float = 1.0) -> int:
    """The oracle's action with the true hole at ``hole_xy_mm`` from the tip (tip above the top)."""
    hx, hy = hole_xy_mm
    return policy.act(np.zeros(8), {"part_tip_rel_hole_m": (-hx * 1e-3, -hy * 1e-3, z_mm * 1e-3)})


def _variant(tmp_path: Path, base: str, body: str) -> Path:
    path = tmp_path / f"{base}-variant.yaml"
    path.write_text(f"extends: {TASKS / base}.yaml\nname: {base}-variant\n{body}")
    return path


@pytest.fixture(scope="module")
def omni() -> OraclePolicy:
    return OraclePolicy(load_task(TASKS / "peg-omni.yaml"))


def test_the_default_mode_is_roles() -> None:
    assert OracleConfig().mode == "roles"
    assert load_task(TASKS / "peg.yaml").oracle.mode == "roles"
    assert load_task(TASKS / "peg-omni.yaml").oracle.mode == "direction"


@pytest.mark.parametrize("angle_deg", sorted(OMNI_EXPECTED))
@pytest.mark.parametrize("dist_mm", [0.8, 2.0, 3.0])
@pytest.mark.parametrize("skew_deg", [-20.0, 0.0, 20.0])
def test_direction_oracle_slides_toward_the_hole_in_each_of_8_directions(
    omni: OraclePolicy, angle_deg: int, dist_mm: float, skew_deg: float
) -> None:
    """Within ±20° of a compass direction (its sector: ±22.5°) the oracle picks that direction's matrix."""
    a = math.radians(angle_deg + skew_deg)
    names = load_task(TASKS / "peg-omni.yaml").action_names
    hole = (dist_mm * math.cos(a), dist_mm * math.sin(a))
    assert names[_act(omni, hole)] == OMNI_EXPECTED[angle_deg]


def test_direction_oracle_captures_and_inserts_with_k4(omni: OraclePolicy) -> None:
    names = load_task(TASKS / "peg-omni.yaml").action_names
    assert names[_act(omni, (0.35, -0.35))] == "K4"  # within the 0.4 mm capture radius on both axes
    assert names[_act(omni, (-0.39, 0.1))] == "K4"
    # peg-omni takes K4 on the lateral capture alone: a tilted tip below the top 2 mm off slides on
    assert load_task(TASKS / "peg-omni.yaml").oracle.inserted_depth_mm is None
    assert names[_act(omni, (2.0, 2.0), z_mm=-0.1)] == "K1+x+y"
    assert names[_act(omni, (0.3, 0.2), z_mm=-2.0)] == "K4"
    assert names[_act(omni, (0.45, 0.0))] == "K2"  # just outside the capture radius


def test_direction_oracle_treats_an_axis_within_align_mm_as_aligned(omni: OraclePolicy) -> None:
    names = load_task(TASKS / "peg-omni.yaml").action_names
    # (0.5, 0.29) mm: 30° from +x, nearer the diagonal; but 0.29 mm < align_mm 0.3 is aligned in y
    assert names[_act(omni, (0.5, 0.29))] == "K2"
    assert names[_act(omni, (0.5, 0.31))] == "K1+x+y"
    assert names[_act(omni, (-0.29, -0.6))] == "K3"
    assert names[_act(omni, (-0.31, -0.6))] == "K1-x-y"


def test_lateral_directions_of_the_omni_set() -> None:
    task = load_task(TASKS / "peg-omni.yaml")
    dirs = dict(zip(task.action_names, lateral_directions(task), strict=True))
    assert dirs["K4"] is None
    for angle, name in OMNI_EXPECTED.items():
        a = math.radians(angle)
        np.testing.assert_allclose(dirs[name], [math.cos(a), math.sin(a)], atol=1e-12)


def test_direction_and_roles_agree_on_the_paper_quadrant_where_they_should(tmp_path: Path) -> None:
    """peg.yaml (K1–K4, hole toward +x/−y): the same pick when captured, aligned on one axis, or
    both off within 22.5° of the diagonal; near an axis the direction oracle takes K2/K3 where the
    roles oracle keeps K1 until aligned within align_mm."""
    roles = OraclePolicy(load_task(TASKS / "peg.yaml"))
    direction = OraclePolicy(load_task(_variant(tmp_path, "peg", "oracle: {mode: direction}\n")))
    names = load_task(TASKS / "peg.yaml").action_names
    agree = 0
    for hx in np.arange(0.0, 6.01, 0.1):
        for hy in np.arange(0.0, -6.01, -0.1):
            r, d = _act(roles, (hx, hy)), _act(direction, (hx, hy))
            captured = abs(hx) < 0.4 and abs(hy) < 0.4
            aligned = abs(hx) < 0.3 or abs(hy) < 0.3
            near_diagonal = abs(math.degrees(math.atan2(-hy, hx)) - 45.0) < 22.5
            if captured or aligned or near_diagonal:
                assert d == r, (hx, hy, names[r], names[d])
                agree += 1
            else:  # near an axis, both off: the axis's own matrix, not the diagonal
                assert names[r] == "K1" and names[d] in ("K2", "K3"), (hx, hy, names[d])
    assert agree > 1000  # the loop covered all the cases
    # peg.yaml keeps the depth rule: K4 once 0.05 mm below the top, wherever the tip is
    assert names[_act(roles, (3.0, -3.0), z_mm=-0.06)] == "K4"
    assert names[_act(roles, (3.0, -3.0), z_mm=-0.04)] == "K1"
    for z in (1.0, -0.1):  # and K4 once inserting, wherever the hole
        assert names[_act(direction, (3.0, -0.5), z_mm=z)] == ("K4" if z < 0 else "K2")


def test_direction_mode_on_position_actions(tmp_path: Path) -> None:
    """The conventional method's actions move the reference: their directions are read as written."""
    policy = OraclePolicy(load_task(_variant(tmp_path, "peg-conventional", "oracle: {mode: direction}\n")))
    names = load_task(TASKS / "peg-conventional.yaml").action_names
    assert names[_act(policy, (2.0, -2.0))] == "+x-y"
    assert names[_act(policy, (2.0, -0.1))] == "+x"
    assert names[_act(policy, (0.1, -2.0))] == "-y"
    assert names[_act(policy, (0.1, 0.1))] == "hold"


def test_direction_mode_needs_a_captured_action_and_a_sliding_one(tmp_path: Path) -> None:
    bad_role = _variant(tmp_path, "peg", "oracle: {mode: direction, roles: {captured: K9}}\n")
    with pytest.raises(TaskError, match=r"oracle\.roles\.captured: no action named 'K9'"):
        load_task(bad_role)
    only_k4 = _variant(
        tmp_path, "peg", "stiffness: {actions: [K4, K2]}\noracle: {mode: direction, roles: {captured: K2}}\n"
    )
    with pytest.raises(ValueError, match="needs an action that slides the tip sideways"):
        OraclePolicy(load_task(only_k4))
