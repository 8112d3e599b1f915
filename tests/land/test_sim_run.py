"""``land_sim``'s summary against the simulator's truth: which contact is the touchdown."""

from vlcli.land.sim_run import _last_touchdown


def _contact(t_s, contact_speed_mps):
    return {"position_ned_m": [0.0, 0.0, 0.0], "speed_mps": contact_speed_mps, "t_s": t_s,
            "pad_ned_m": [0.0, 0.0, 0.0], "offset_ne_m": [0.0, 0.0], "error_m": 0.0,
            "on_pad": True, "contact_speed_mps": contact_speed_mps}


def test_the_touchdown_is_the_last_ones_first_contact_not_its_bounce():
    # seed 6 on the heaving deck: down at 0.881 m/s, then a 5 ms hop (the thrust spinning
    # down lifts it off the sinking deck) that meets it again at 0.001 m/s
    landing = [_contact(29.295, 0.881), _contact(29.3, 0.001)]
    assert _last_touchdown(landing) == 0
    # a gust touching down during the take-off is not the landing; nor are hops a while apart
    assert _last_touchdown([_contact(3.0, 0.2), *landing]) == 1
    assert _last_touchdown([_contact(3.0, 0.2), _contact(3.2, 0.0), *landing,
                            _contact(29.31, 0.0)]) == 2
    assert _last_touchdown([_contact(29.295, 0.881), _contact(29.9, 0.3)]) == 1
    assert _last_touchdown([_contact(29.295, 0.881)]) == 0
