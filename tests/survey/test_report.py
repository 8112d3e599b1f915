"""The verdict for each kind of pad as built, and the surveyed pad passing the pad checks."""

import dataclasses

import numpy as np

from vlcli.pad import Marker, Pad
from vlcli.pad.file import pad_from_dict, pad_to_dict
from vlcli.pad.resolve import resolve_pad
from vlcli.survey.report import MarkerSurvey, surveyed_pad, verdict
from vlcli.survey.sheets import tiling

AR8 = resolve_pad("aruco-8")
A4 = tiling(AR8, "a4")


def survey_of(marker, shift_mm, sigma_mm=0.05, t=A4):
    shift = np.asarray(shift_mm, float) / 1000
    moved = dataclasses.replace(marker, center_m=tuple(np.asarray(marker.center_m) + shift),
                                tolerance_m=0.0003)
    return MarkerSurvey(marker, moved, shift, np.eye(2) * (sigma_mm / 1000) ** 2, 0.0, 1e-4,
                        0.0, 0.0, sigma_mm / 1000, 6, tuple(t.shares(marker)))


def test_the_sheet_furthest_off_is_named_first():
    ms = [survey_of(m, (0.2, 0.1)) for m in AR8.markers]
    ms[2] = survey_of(AR8.marker(1), (2.4, 0.0))  # sheet 14
    ms[5] = survey_of(AR8.marker(4), (0.0, -1.5))  # sheet 41
    v = verdict(ms, A4)
    assert not v.ok and v.markers == (1, 4) and v.sheets == (14, 41)
    assert v.text == ("sheet 14 (row 2 / col 5) is 2.4 mm (sigma 0.05 mm) off (marker 1): "
                      "re-tape it, or fly with the surveyed file; also off: sheet 41 1.5 mm")


def test_more_than_taping_explains_asks_for_the_right_pad_file():
    ms = [survey_of(m, (40.0, 0.0) if m.id == 3 else (0.0, 0.0)) for m in AR8.markers]
    v = verdict(ms, A4)
    assert v.text.startswith("sheet 34 (row 4 / col 7) is 40.0 mm")
    assert "more than taping explains: is it the pad file it was printed from?" in v.text
    assert "more than taping" not in verdict([survey_of(m, (5.0, 0.0)) for m in AR8.markers],
                                             A4).text


def test_a_marker_across_a_cut_names_both_sheets():
    ms = [survey_of(m, (3.0, 0.0) if m.id in (246, 164) else (0.0, 0.0)) for m in AR8.markers]
    v = verdict(ms, A4)
    assert v.text.startswith("markers 246, 164, across sheet 23 (row 3 / col 5) and sheet 32 "
                             "(row 4 / col 5), are 3.0 mm (sigma 0.05 mm) off: re-tape them")
    assert v.sheets == (23, 32)


def test_within_the_tolerance_or_within_the_noise_is_fine():
    ms = [survey_of(m, (0.6, -0.5)) for m in AR8.markers]
    v = verdict(ms, A4)
    assert v.ok and v.text.startswith("the pad is as its file says: every marker within 1 mm")
    # 1.2 mm off but with a 0.5 mm sigma: not shown to be off, and the survey is not firm
    loose = [survey_of(m, (1.2, 0.0), sigma_mm=0.5) for m in AR8.markers]
    v = verdict(loose, A4)
    assert v.ok and "more photos, closer" in v.text
    strict = verdict([survey_of(m, (0.6, 0.0)) for m in AR8.markers], A4, tolerance_m=0.5e-3)
    assert not strict.ok and len(strict.markers) == len(AR8.markers)


def test_one_sheet_cannot_be_re_taped():
    pad = resolve_pad("aruco-single")
    t = tiling(pad, "a3")
    v = verdict([survey_of(pad.markers[0], (0.0, 2.0), t=t)], t)
    assert v.text.startswith("marker 0 is 2.0 mm (sigma 0.05 mm) off: the print is not what "
                             "the pad file says") and v.sheets == ()


def test_markers_whose_quiet_zones_touched_pass_the_checks_as_built():
    # two markers printed with their 10 mm quiet zones just touching; one moved 0.5 mm closer
    a = Marker(1, 0.1, (-0.06, 0.0), "DICT_4X4_50", quiet_zone_m=0.01)
    b = Marker(2, 0.1, (0.06, 0.0), "DICT_4X4_50", quiet_zone_m=0.01)
    pad = Pad("tight", (a, b), bounds_m=(-0.2, -0.1, 0.2, 0.1))
    pad_from_dict(pad_to_dict(pad))  # as printed: fine
    t = tiling(pad, "a3")
    built = surveyed_pad(pad, [survey_of(a, (0.5, 0.0), t=t), survey_of(b, (0.0, 0.0), t=t)])
    checked = pad_from_dict(pad_to_dict(built))
    assert checked.marker(1).center_m[0] == -0.0595
    assert abs(checked.marker(1).quiet_zone_m - 0.0095) < 1e-9
    assert checked.marker(2).quiet_zone_m == 0.01
    # a pad that passes as it is keeps its quiet zones
    loose = surveyed_pad(AR8, [survey_of(m, (0.5, 0.0)) for m in AR8.markers])
    assert [m.quiet_zone_m for m in loose.markers] == [m.quiet_zone_m for m in AR8.markers]
    assert loose.tolerance_m == 0.0003 and loose.description.endswith("(surveyed)")
