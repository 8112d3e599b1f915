"""Stepping a vl sim Vehicle in the tests, with an optional action before each step."""


def run(v, seconds, each_step=None):
    for _ in range(int(round(seconds / v.dt_s))):
        if each_step is not None:
            each_step(v)
        v.step()
