"""``vl survey-pad``'s core: the pad as built, from a handful of photos (docs/survey-pad.md).

:mod:`.sheets` says which printed sheet holds which marker (as ``vl make-pad`` tiles the pad),
:mod:`.observe` turns photos into marker corners and first camera poses, :mod:`.adjust` is the
bundle adjustment, :mod:`.report` the surveyed pad, the verdict and the ``survey`` section, and
:mod:`.run` ties them together with the files.
"""
