"""Bad input in the add-on (bpy, own process: tests/blender/check_faults.py) and the oddly
scaled BVH in core: a figure 3.9 m tall imports as the file says, with a warning, and the
importer's Scale / Target Height bring it to scale."""
import pytest

from blender.runner import run_script
from core import mocap
from core.mocap.synthetic import walk_bvh_text
from faults import record
from mocap_fixtures import scaled_bvh

BIG = 2.3  # the synthetic walk is ~1.7 m tall: 2.3 times that is 3.9 m


@pytest.fixture
def big_bvh(tmp_path):
    path = tmp_path / "big_walk.bvh"
    path.write_text(scaled_bvh(walk_bvh_text(frames=30), BIG))
    return path


def test_an_oddly_scaled_bvh_imports_faithfully_says_so_and_can_be_scaled(big_bvh):
    clip = mocap.load(big_bvh)
    h = mocap.figure_height_m(clip)
    assert 3.6 < h < 4.2 and clip.units == "cm", "imported as the file says, not silently rescaled"
    note = mocap.scale_note(clip)
    assert note and "m tall" in note and "Scale 0.4" in note and "Target Height" in note and "\n" not in note
    assert abs(mocap.figure_height_m(mocap.load(big_bvh, target_height=1.7)) - 1.7) < 1e-6
    assert abs(mocap.figure_height_m(mocap.load(big_bvh, scale=0.5)) - h / 2) < 1e-6
    assert mocap.scale_note(mocap.load(big_bvh, target_height=1.7)) is None
    with pytest.raises(ValueError, match="positive"):
        mocap.load(big_bvh, scale=0.0)
    record("a BVH 3.9 m tall (twice the usual scale)", lost=None)


def test_every_number_property_of_the_add_on_stays_finite_in_its_limits(tmp_path, big_bvh):
    out = run_script("check_faults.py", tmp_path, big_bvh, user_dir=tmp_path, timeout=240)
    assert out["checked"] >= 5 * 10 and not out["bad"], out["bad"]
    for name, (lo, hi) in {**out["limits"], **out["operator_limits"]}.items():
        # Blender's defaults are +-2^31 (ints) and +-3.4e38 (floats): no limit at all; a seed may
        # use the whole positive int range
        unlimited = lo <= -2**31 or hi > 2**31 - 1 or (hi == 2**31 - 1 and not name.endswith("seed"))
        assert not unlimited, f"{name} has no hard limits ({lo}, {hi})"
    h = out["height_as_is"]
    assert 3.5 < h < 4.3
    assert abs(out["height_half"] - h / 2) < 0.02 * h and abs(out["height_target"] - 1.7) < 0.1
    record("NaN / inf / 1e300 typed into an add-on number field", runs=out["checked"], lost=None)
    nan = out["nan_export"]
    assert f"bone '{nan['bone']}' is NaN or infinite at frame" in nan["message"] and "F-curve" in nan["message"], nan
    assert "\n" not in nan["message"].strip() and nan["jobs"] == [], "one line, and no job made"
    record("NaN key in an exported Blender action (broken F-curve)", survived=1, lost=None)
