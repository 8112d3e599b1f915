"""Target filters: the pose, the attitude and the rangefinder in, a ``TargetState`` out.

:mod:`.config` is the configuration every filter factory takes, :mod:`.measurement` turns one
``Measurement`` into the pad's position relative to the vehicle in the local level frame (with
its covariance), :mod:`.kf` is the Kalman filter ``kf`` and :mod:`.latest` the unfiltered
``none``. docs/filters.md describes them.
"""

from vlcli.filtering.config import FilterConfig, filter_config

__all__ = ["FilterConfig", "filter_config"]
