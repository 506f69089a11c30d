"""Bad input: one error type (MocapFormatError) naming the file and the line, never a crash.

The shared malformed/EXPECTED.tsv files first, then cases of each kind generated here
from tiny valid files (truncations anywhere, wrong counts, bad tokens, bad structure,
random mutations), since the list of real-world breakages is longer than any folder.
"""
import csv
import random
import re

import numpy as np
import pytest

from core.errors import MocapFormatError
from core.mocap import load
from mocap_fixtures import TINY_ASF, TINY_BVH, tiny_amc
from conftest import MOCAP, mocap

KNOWN_CHANNELS = {f"{a}{k}" for a in "xyz" for k in ("position", "rotation")}


def _expected_rows():
    path = MOCAP / "malformed" / "EXPECTED.tsv"
    if not path.exists():
        return [pytest.param(None, None, marks=pytest.mark.skip("../shared/mocap is not present"))]
    with open(path) as f:
        return [pytest.param(r["file"], r["expected"], id=r["file"]) for r in csv.DictReader(f, delimiter="\t")]


def _load_malformed(name):
    """Load a file of malformed/: an AMC with a CMU subject's ASF, an ASF with a CMU AMC."""
    path = mocap(f"malformed/{name}")
    if name.endswith(".amc"):
        return load(path, asf=mocap("cmu/asf/01.asf")), path
    if name.endswith(".asf"):
        return load(mocap("cmu/amc/01_01.amc"), asf=path), path
    return load(path), path


def _lines(path):
    return path.read_text(errors="replace").splitlines()


def _expected_line(name, path):
    """The line an error in this file must name, found from the file itself (None: no check)."""
    lines = _lines(path)
    if name in ("trunc_mid_frame.bvh",):
        return len(lines)
    if name == "row_short_one_value.bvh":
        start = next(i for i, s in enumerate(lines) if s.strip().lower().startswith("frame time")) + 1
        counts = [len(s.split()) for s in lines[start:]]
        usual = max(set(counts), key=counts.count)
        return start + 1 + next(k for k, c in enumerate(counts) if c != usual)
    if name in ("nan_inf_values.bvh", "amc_nan_value.amc"):
        return 1 + next(i for i, s in enumerate(lines) if re.search(r"(?i)(^|\s)[-+]?(nan|inf)", s))
    if name == "unknown_channel_name.bvh":
        return 1 + next(i for i, s in enumerate(lines) if s.split()[:1] == ["CHANNELS"]
                        and any(w.lower() not in KNOWN_CHANNELS for w in s.split()[2:]))
    if name == "amc_trunc_mid_frame.amc":
        return 1 + max(i for i, s in enumerate(lines) if s.strip().isdigit())
    if name == "amc_missing_bone_in_frame.amc":
        starts = [i for i, s in enumerate(lines) if s.strip().isdigit()] + [len(lines)]
        sizes = [b - a for a, b in zip(starts, starts[1:])]
        return 1 + starts[next(k for k, s in enumerate(sizes) if s < sizes[0])]
    return None


NO_LINE = {"empty.bvh", "asf_missing_hierarchy.asf"}  # problems of the whole file


@pytest.mark.parametrize("name,expected", _expected_rows())
def test_shared_malformed(name, expected):
    if expected == "parse":
        clip, _ = _load_malformed(name)
        assert clip.frames > 0 and np.isfinite(clip.joint_positions()).all()
        return
    with pytest.raises(MocapFormatError) as info:
        _load_malformed(name)
    err, path = info.value, mocap(f"malformed/{name}")
    assert str(path) in str(err) and err.problem
    if name not in NO_LINE:
        assert err.line is not None and f"line {err.line}:" in str(err)
        want = _expected_line(name, path)
        if want is not None:
            assert err.line == want, str(err)


def test_expected_formats_give_what_they_say():
    """The 'parse' files read as the note says: 20 frames, one-line data, default degrees."""
    one_line, _ = _load_malformed("all_frames_one_line.bvh")
    base, _ = _load_malformed("ok_base_20frames.bvh")
    assert one_line.frames == base.frames == 20
    np.testing.assert_allclose(one_line.joint_positions(), base.joint_positions(), atol=1e-9)
    no_header, _ = _load_malformed("amc_no_header.amc")
    ok, _ = _load_malformed("ok_16_15_first20.amc")
    np.testing.assert_allclose(no_header.motion.angles, ok.motion.angles, atol=1e-12)
    odd, _ = _load_malformed("bvh_anim_nonstandard_formatting.bvh")
    assert odd.frames == 2 and [j.name for j in odd.skeleton.joints] == ["Base", "End", "End2"]


# ---- generated cases ------------------------------------------------------------------------

def _write(tmp_path, name, text, binary=False):
    path = tmp_path / name
    path.write_bytes(text) if binary else path.write_text(text)
    return path


def _load_text(tmp_path, text, kind="bvh"):
    """Load a BVH text, an AMC text (on TINY_ASF) or an ASF text (with tiny_amc())."""
    if kind == "bvh":
        return load(_write(tmp_path, "t.bvh", text))
    if kind == "amc":
        return load(_write(tmp_path, "t.amc", text), asf=_write(tmp_path, "t.asf", TINY_ASF))
    return load(_write(tmp_path, "t.amc", tiny_amc()), asf=_write(tmp_path, "t.asf", text))


def _raises(tmp_path, text, kind="bvh", line=None, words=()):
    """Assert a MocapFormatError naming the file (and `line`, and the `words` of the problem)."""
    with pytest.raises(MocapFormatError) as info:
        _load_text(tmp_path, text, kind)
    err = info.value
    assert str(tmp_path) in err.path and err.path in str(err)
    if line is not None:
        assert err.line == line, str(err)
    for w in words:
        assert w.lower() in err.problem.lower(), str(err)
    return err


def _line_of(text, needle, nth=0):
    """1-based line of the nth line containing needle."""
    hits = [i for i, s in enumerate(text.splitlines(), 1) if needle in s]
    return hits[nth]


def _line_eq(text, exact):
    """1-based line whose stripped text is `exact`."""
    return next(i for i, s in enumerate(text.splitlines(), 1) if s.strip() == exact)


def test_tiny_fixtures_are_valid(tmp_path):
    bvh = _load_text(tmp_path, TINY_BVH)
    assert bvh.frames == 3 and len(bvh.skeleton.joints) == 5 and bvh.units == "cm"
    amc = _load_text(tmp_path, tiny_amc(), "amc")
    assert amc.frames == 3 and len(amc.skeleton.joints) == 7
    assert 1.0 < amc.height_m() < 2.0


BVH_LAST_ROW = TINY_BVH.rstrip("\n").rfind("\n") + 1
BVH_CUTS = sorted(set(np.linspace(1, BVH_LAST_ROW + 20, 60).astype(int)) | {BVH_LAST_ROW})


@pytest.mark.parametrize("cut", BVH_CUTS)
def test_bvh_truncated_anywhere(tmp_path, cut):
    """Cut before the last row's last value: always a clear error (hierarchy, header or data)."""
    err = _raises(tmp_path, TINY_BVH[:cut])
    assert err.line is not None


def test_bvh_extra_rows_use_declared_count(tmp_path):
    text = TINY_BVH.replace("Frames: 3", "Frames: 2")
    assert _load_text(tmp_path, text).frames == 2


def _bvh_cases():
    t = TINY_BVH
    data = t.splitlines()
    row2 = _line_of(t, "1.0 95.0 2.0")
    unbraced = t.replace("End Site\n\t\t\t{\n\t\t\t\tOFFSET 0.0 20.0 0.0\n\t\t\t}", "End Site\n\t\t\t\tOFFSET 0.0 20.0 0.0")
    return {
        "frames_more_than_rows": (t.replace("Frames: 3", "Frames: 5"), _line_of(t, "2.0 95.0 4.0"), ["5", "3"]),
        "frames_not_a_number": (t.replace("Frames: 3", "Frames: three"), _line_of(t, "Frames"), ["frames"]),
        "frames_negative": (t.replace("Frames: 3", "Frames: -3"), _line_of(t, "Frames"), ["frames"]),
        "frames_fraction": (t.replace("Frames: 3", "Frames: 2.5"), _line_of(t, "Frames"), ["frames"]),
        "frames_missing": (t.replace("Frames: 3\n", ""), _line_of(t, "Frame Time") - 1, ["frames"]),
        "frame_time_missing": (t.replace("Frame Time: 0.0333333\n", ""), _line_of(t, "Frame Time"), ["frame time"]),
        "frame_time_text": (t.replace("0.0333333", "fast"), _line_of(t, "Frame Time"), ["frame time", "fast"]),
        "frame_time_nan": (t.replace("0.0333333", "nan"), _line_of(t, "Frame Time"), ["frame time"]),
        "row_one_value_more": (t.replace("1.0 95.0 2.0", "1.0 1.0 95.0 2.0"), row2, ["19", "18"]),
        "row_one_value_less": (t.replace("1.0 95.0 2.0", "95.0 2.0"), row2, ["17", "18"]),
        "value_text": (t.replace("1.0 95.0 2.0", "1.0 abc 2.0"), row2, ["abc"]),
        "value_decimal_comma": (t.replace("1.0 95.0 2.0", "1.0 95,0 2.0"), row2, ["95,0"]),
        "value_two_dots": (t.replace("1.0 95.0 2.0", "1.0 95.0.0 2.0"), row2, ["95.0.0"]),
        "value_windows_nan": (t.replace("1.0 95.0 2.0", "1.0 -1.#IND 2.0"), row2, ["#ind"]),
        "value_inf": (t.replace("1.0 95.0 2.0", "1.0 inf 2.0"), row2, ["inf", "finite"]),
        "value_overflow": (t.replace("1.0 95.0 2.0", "1.0 1e999 2.0"), row2, ["finite"]),
        "channels_count_high": (t.replace("CHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT Head",
                                          "CHANNELS 4 Zrotation Xrotation Yrotation\n\t\tJOINT Head"),
                                _line_of(t, "CHANNELS", 1), ["fewer than 4", "spine"]),
        "channels_count_low": (t.replace("CHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT Head",
                                         "CHANNELS 2 Zrotation Xrotation Yrotation\n\t\tJOINT Head"),
                               _line_of(t, "CHANNELS", 1), ["more than 2", "spine"]),
        "channels_count_text": (t.replace("CHANNELS 3", "CHANNELS three", 1), _line_of(t, "CHANNELS", 1), ["three"]),
        "channel_unknown": (t.replace("Zrotation Xrotation Yrotation", "Zrotation Wrotation Yrotation", 1),
                            _line_of(t, "CHANNELS"), ["wrotation", "hips"]),
        "channel_position_twice": (t.replace("6 Xposition Yposition", "6 Xposition Xposition"), _line_of(t, "CHANNELS"),
                                   ["twice"]),
        "offset_missing": (t.replace("\t\tOFFSET 0.0 10.0 0.0\n", ""), _line_of(t, "OFFSET 0.0 10.0") , ["offset"]),
        "offset_two_values": (t.replace("OFFSET 0.0 10.0 0.0", "OFFSET 0.0 10.0"), _line_of(t, "OFFSET 0.0 10.0") + 1,
                              ["offset", "channels"]),
        "offset_text": (t.replace("OFFSET 0.0 10.0 0.0", "OFFSET 0.0 ten 0.0"), _line_of(t, "OFFSET 0.0 10.0"), ["ten"]),
        "offset_nan": (t.replace("OFFSET 0.0 10.0 0.0", "OFFSET 0.0 NaN 0.0"), _line_of(t, "OFFSET 0.0 10.0"), ["nan"]),
        "two_offsets": (t.replace("\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT Head",
                                  "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tOFFSET 1 2 3\n\t\tJOINT Head"),
                        _line_of(t, "JOINT Head"), ["second offset"]),
        "two_roots": (t.replace("MOTION", "ROOT Other\n{\n\tOFFSET 0 0 0\n}\nMOTION"), _line_of(t, "MOTION"), ["root"]),
        "brace_missing": (t.replace("JOINT Spine\n\t{", "JOINT Spine"), _line_of(t, "JOINT Spine") + 1, ["'{'"]),
        "brace_extra": (t.replace("MOTION", "}\nMOTION"), _line_of(t, "MOTION"), ["}"]),
        "end_site_unbraced": (unbraced, _line_of(unbraced, "OFFSET 0.0 20.0"), ["'{'"]),
        "unknown_keyword": (t.replace("JOINT LeftUpLeg", "BONE LeftUpLeg"), _line_of(t, "JOINT LeftUpLeg"), ["bone"]),
        "no_hierarchy_word": (t.replace("HIERARCHY\n", ""), 1, ["hierarchy"]),
        "no_root": (t.replace("ROOT Hips", "JOINT Hips"), 2, ["root"]),
        "joint_without_name": (t.replace("JOINT Spine", "JOINT"), _line_of(t, "JOINT Spine") + 1, ["name"]),
        "no_motion": ("\n".join(data[:_line_of(t, "MOTION") - 1]) + "\n", _line_of(t, "MOTION") - 1, ["motion"]),
        "no_data_rows": ("\n".join(data[:_line_of(t, "Frame Time")]) + "\n", None, ["frames"]),
        "zero_frames": (t.replace("Frames: 3", "Frames: 0"), _line_of(t, "Frames"), ["0"]),
        "no_channels_anywhere": (re.sub(r"\s*CHANNELS [^\n]*", "", t).replace("Frames: 3", "Frames: 0"), None,
                                 ["channels"]),
        "text_after_motion_word": (t.replace("MOTION", "MOTION\nSpeed: 2"), _line_of(t, "MOTION") + 1, ["frames"]),
    }


@pytest.mark.parametrize("case", sorted(_bvh_cases()))
def test_bvh_broken(tmp_path, case):
    text, line, words = _bvh_cases()[case]
    _raises(tmp_path, text, line=line, words=words)


@pytest.mark.parametrize("garbage", [
    bytes(range(256)) * 4,                            # NULs: binary
    bytes(random.Random(1).randrange(128, 256) for _ in range(3000)),  # no NUL, not UTF-8
    b"\x89PNG\r\n\x1a\n" + b"\xff" * 100,
    b"   \n\t\n",                                     # blank
    b"HIERARCHY",                                     # one word
    "MOTION\nFrames: 2\nFrame Time: 0.1\n1 2\n3 4\n".encode(),
])
def test_bvh_garbage(tmp_path, garbage):
    with pytest.raises(MocapFormatError) as info:
        load(_write(tmp_path, "g.bvh", garbage, binary=True))
    assert str(tmp_path) in str(info.value)


@pytest.mark.parametrize("variant", ["bom", "crlf", "cr_tabs_spaces", "lowercase", "wrapped_rows", "compact_header",
                                     "spread_header"])
def test_bvh_harmless_variants_parse(tmp_path, variant):
    """Formatting that real exporters produce is not an error and gives the same clip."""
    t = TINY_BVH
    if variant == "bom":
        raw = b"\xef\xbb\xbf" + t.encode()
    elif variant == "crlf":
        raw = t.replace("\n", "\r\n").encode()
    elif variant == "cr_tabs_spaces":
        raw = t.replace("\t", "  ").replace(" ", " \t ").encode()
    elif variant == "lowercase":
        raw = re.sub(r"HIERARCHY|ROOT|JOINT|OFFSET|CHANNELS|End Site|MOTION|Frames|Frame Time",
                     lambda m: m.group().lower(), t).encode()
    elif variant == "compact_header":
        raw = t.replace("Frames: 3", "Frames:3").replace("Frame Time: ", "Frame Time:").encode()
    elif variant == "spread_header":
        raw = t.replace("MOTION\nFrames: 3\nFrame Time: ", "MOTION Frames :\n3 FRAME\nTIME :\n").encode()
    else:
        head, rows = t.split("Frame Time: 0.0333333\n")
        values = rows.split()
        raw = (head + "Frame Time: 0.0333333\n" + "\n".join(" ".join(values[k:k + 7]) for k in range(0, len(values), 7))).encode()
    clip = load(_write(tmp_path, "v.bvh", raw, binary=True))
    ref = load(_write(tmp_path, "ref.bvh", t))
    np.testing.assert_allclose(clip.joint_positions(), ref.joint_positions(), atol=1e-12)


# ---- AMC and ASF ---------------------------------------------------------------------------

def _amc_cases():
    t = tiny_amc()
    f2 = _line_eq(t, "2")  # the line of frame number 2
    ltibia2 = _line_of(t, "ltibia", 1)
    return {
        "unknown_bone": (t.replace("spine 2 3 4", "spinal 2 3 4"), _line_of(t, "spine 2 3 4"), ["spinal"]),
        "too_many_values": (t.replace("ltibia 2", "ltibia 2 3"), ltibia2, ["ltibia", "2 values", "1"]),
        "too_few_values": (t.replace("lfemur 2 3 4", "lfemur 2 3"), _line_of(t, "lfemur 2 3 4"), ["lfemur"]),
        "missing_bone": (t.replace("ltibia 2\n", ""), f2, ["ltibia", "frame 2"]),
        "extra_bone_later": (t.replace("ltibia 2\n", "ltibia 2\nhead 0\n"), _line_of(t, "ltibia 2") + 1, ["head"]),
        "bone_twice": (t.replace("ltibia 2\n", "ltibia 2\nltibia 2\n"), ltibia2 + 1, ["twice"]),
        "nan": (t.replace("ltibia 2", "ltibia nan"), ltibia2, ["nan"]),
        "inf": (t.replace("ltibia 2", "ltibia -inf"), ltibia2, ["inf"]),
        "text_value": (t.replace("ltibia 2", "ltibia two"), ltibia2, ["two"]),
        "frame_number_gap": (t.replace("\n3\n", "\n4\n"), _line_eq(t, "3"), ["frame 4 follows frame 2"]),
        "frame_number_repeat": (t.replace("\n3\n", "\n2\n"), _line_eq(t, "3"), ["frame 2 follows frame 2"]),
        "values_before_frame": ("root 0 0 0 0 0 0\n" + t, 1, ["frame"]),
        "no_frames": (":FULLY-SPECIFIED\n:DEGREES\n", None, ["no frames"]),
        "frame_without_values": (":FULLY-SPECIFIED\n:DEGREES\n1\n2\n", 3, ["no bone values"]),
        "truncated_mid_frame": (t[:t.rindex("rfemur")], _line_eq(t, "3"), ["ends inside", "frame 3"]),
        "truncated_mid_line": (t[:t.rindex("rfemur") + 9], _line_of(t, "rfemur 3"), ["rfemur"]),
    }


@pytest.mark.parametrize("case", sorted(_amc_cases()))
def test_amc_broken(tmp_path, case):
    text, line, words = _amc_cases()[case]
    _raises(tmp_path, text, "amc", line=line, words=words)


def test_amc_without_header_is_degrees(tmp_path):
    a = _load_text(tmp_path, tiny_amc(header=False), "amc")
    b = _load_text(tmp_path, tiny_amc(header=True), "amc")
    np.testing.assert_allclose(a.motion.angles, b.motion.angles)


def _asf_cases():
    t = TINY_ASF
    dof = _line_of(t, "dof rx ry rz")
    no_end = t.replace("limits (-10.0 170.0)\n  end\n  begin\n     id 3", "limits (-10.0 170.0)\n  begin\n     id 3", 1)
    return {
        "dof_unknown": (t.replace("dof rx ry rz", "dof rx rw rz", 1), dof, ["rw"]),
        "dof_twice": (t.replace("dof rx ry rz", "dof rx rx rz", 1), dof, ["twice"]),
        "dof_translation": (t.replace("dof rx ry rz", "dof tx ry rz", 1), dof, ["translation"]),
        "limits_fewer_than_dofs": (t.replace("           (-60.0 70.0)\n", "", 1), _line_of(t, "name lfemur") - 2,
                                   ["3 dofs but 2 limits"]),
        "limits_more_than_dofs": (t.replace("    limits (-10.0 170.0)", "    limits (-10.0 170.0)\n (0 1)", 1),
                                  _line_of(t, "name ltibia") - 2, ["1 dofs but 2 limits"]),
        "limit_min_above_max": (t.replace("(-10.0 170.0)", "(170.0 -10.0)", 1), _line_of(t, "(-10.0 170.0)"),
                                ["minimum"]),
        "limit_one_value": (t.replace("(-10.0 170.0)", "(-10.0)", 1), _line_of(t, "(-10.0 170.0)"), ["two values"]),
        "limit_text": (t.replace("(-10.0 170.0)", "(-10.0 lots)", 1), _line_of(t, "(-10.0 170.0)"), ["lots"]),
        "limit_nan": (t.replace("(-10.0 170.0)", "(nan 170.0)", 1), _line_of(t, "(-10.0 170.0)"), ["nan"]),
        "direction_nan": (t.replace("direction 0 1 0", "direction 0 NaN 0", 1), _line_of(t, "direction 0 1 0"),
                          ["nan"]),
        "direction_two_values": (t.replace("direction 0 1 0", "direction 0 1", 1), _line_of(t, "direction 0 1 0"),
                                 ["direction"]),
        "direction_zero": (t.replace("direction 0 1 0", "direction 0 0 0", 1), _line_of(t, "name spine") - 2,
                           ["direction"]),
        "length_nan": (t.replace("length 10", "length nan", 1), _line_of(t, "length 10"), ["nan"]),
        "length_negative": (t.replace("length 10", "length -10", 1), _line_of(t, "length 10"), ["negative"]),
        "length_missing": (t.replace("     length 10\n", "", 1), _line_of(t, "name spine") - 2, ["length"]),
        "axis_nan": (t.replace("axis 0 0 20  XYZ", "axis 0 nan 20  XYZ", 1), _line_of(t, "axis 0 0 20"), ["nan"]),
        "axis_order_bad": (t.replace("axis 0 0 20  XYZ", "axis 0 0 20  XYQ", 1), _line_of(t, "axis 0 0 20"), ["xyq"]),
        "axis_short": (t.replace("axis 0 0 20  XYZ", "axis 0 20", 1), _line_of(t, "axis 0 0 20"), ["axis"]),
        "root_order_bad": (t.replace("order TX TY TZ RX RY RZ", "order TX TY TZ RX RY RQ"), _line_of(t, "order"),
                           ["rq"]),
        "root_axis_bad": (t.replace("   axis XYZ", "   axis XXZ"), _line_of(t, "   axis XYZ"), ["xxz"]),
        "root_position_nan": (t.replace("position 0 0 0", "position 0 nan 0"), _line_of(t, "position"), ["nan"]),
        "angle_unit_bad": (t.replace("angle deg", "angle grad"), _line_of(t, "angle deg"), ["grad"]),
        "length_unit_zero": (t.replace("length 0.45", "length 0"), _line_of(t, "length 0.45"), ["length"]),
        "no_hierarchy": (t[:t.index(":hierarchy")], None, [":hierarchy"]),
        "no_root": (t.replace(":root", ":rooot"), None, [":root"]),
        "hierarchy_unknown_bone": (t.replace("spine head", "spine neck"), _line_of(t, "spine head"), ["neck"]),
        "hierarchy_two_parents": (t.replace("spine head", "spine head ltibia"), _line_of(t, "spine head"),
                                  ["two parents"]),
        "bone_not_connected": (t.replace("    spine head\n", ""), _line_of(t, "name head") - 2, ["head"]),
        "hierarchy_cycle": (t.replace("root lfemur rfemur spine", "root lfemur rfemur\n    head spine"),
                            _line_of(t, "name spine") - 2, ["spine", "not connected"]),
        "bone_without_end": (no_end, _line_of(no_end, "id 3") - 1, ["begin", "no 'end'"]),
        "bone_defined_twice": (t.replace("name rtibia", "name ltibia"), _line_of(t, "name rtibia") - 2, ["twice"]),
        "bone_without_name": (t.replace("     name head\n", ""), _line_of(t, "name head") - 2, ["name"]),
        "text_before_sections": ("hello\n" + t, 1, ["hello"]),
        "section_twice": (t + ":bonedata\n", len(t.splitlines()) + 1, ["twice"]),
    }


@pytest.mark.parametrize("case", sorted(_asf_cases()))
def test_asf_broken(tmp_path, case):
    text, line, words = _asf_cases()[case]
    _raises(tmp_path, text, "asf", line=line, words=words)


ASF_LAST = TINY_ASF.rindex("spine head")


@pytest.mark.parametrize("cut", sorted(set(np.linspace(1, ASF_LAST + 5, 40).astype(int))))
def test_asf_truncated_anywhere(tmp_path, cut):
    """Cut before the last hierarchy entry is complete: always a clear error."""
    _raises(tmp_path, TINY_ASF[:cut], "asf")


def test_amc_on_skeleton_without_its_bones(tmp_path):
    """An AMC of another bone set (here: a bone the skeleton lacks) names the bone and the ASF."""
    err = _raises(tmp_path, tiny_amc().replace("spine 1 2 3", "chest 1 2 3"), "amc", words=["chest", "t.asf"])
    assert err.line == _line_of(tiny_amc(), "spine 1 2 3")


# ---- random mutations: whatever happens, a clip or a MocapFormatError ------------------------

REPLACEMENTS = ["nan", "abc", "{", "}", "-1", "0", "1e999", "JOINT", "End", "Site", "OFFSET", "CHANNELS", ":",
                "begin", "end", "root", "dof", "limits", "(", ")", "3", "\x00", ":DEGREES", "1.5.2"]


def _mutate(text, rng):
    tokens = re.split(r"(\s+)", text)
    for _ in range(rng.randint(1, 3)):
        if not tokens:
            break
        k = rng.randrange(len(tokens))
        op = rng.random()
        if op < 0.35:
            tokens[k] = ""
        elif op < 0.7:
            tokens[k] = rng.choice(REPLACEMENTS)
        elif op < 0.85:
            tokens.insert(k, rng.choice(REPLACEMENTS + [" ", "\n"]))
        else:
            tokens = tokens[:k]
    return "".join(tokens) or " "


@pytest.mark.parametrize("kind", ["bvh", "amc", "asf"])
def test_random_mutations_never_crash(tmp_path, kind):
    base = {"bvh": TINY_BVH, "amc": tiny_amc(), "asf": TINY_ASF}[kind]
    rng = random.Random(f"mutations-{kind}")
    outcomes = {"ok": 0, "error": 0}
    for _ in range(int(__import__("os").environ.get("MUTATIONS", 150))):
        text = _mutate(base, rng)
        try:
            clip = _load_text(tmp_path, text, kind)
        except MocapFormatError as e:
            assert e.path and str(tmp_path) in str(e)
            outcomes["error"] += 1
        else:
            assert clip.frames > 0
            assert np.isfinite(clip.joint_positions()).all()
            outcomes["ok"] += 1
    assert outcomes["error"] > 30  # the mutations do break things
