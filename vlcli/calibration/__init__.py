"""Camera calibration from views of a board (Zhang's method, as OpenCV implements it).

- :mod:`.views`: board corners found in one image (ChArUco or chessboard).
- :mod:`.inputs`: image files, globs, folders and videos turned into frames.
- :mod:`.capture`: "the board is still and in a new place" selection, live capture.
- :mod:`.solve`: one calibration per model, with standard deviations and per-view errors.
- :mod:`.robust`: unusable views set aside, outlier views rejected one at a time.
- :mod:`.quality`: a plain verdict and advice.
- :mod:`.report`: coverage, undistorted sample and per-view error images.
- :mod:`.check`: the error of an existing calibration on new views.
- :mod:`.run`: the whole job, as ``vl calibrate`` runs it.
- :mod:`.synthetic`: board views rendered by the synthetic camera (tests, benchmarks).
"""
