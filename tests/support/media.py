"""Test inputs written on the spot: small videos and OpenCV dictionary files."""

import numpy as np


def write_video(path, levels, fps=10, size=(32, 24), fourcc="MJPG"):
    """A video of flat grey frames, one per level, written with cv2.VideoWriter."""
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, size)
    assert writer.isOpened()
    for level in levels:
        writer.write(np.full((size[1], size[0], 3), level, np.uint8))
    writer.release()
    return path


def write_dictionary(path, markers=12, bits=5, seed=3, name=None):
    """A dictionary file as OpenCV writes it (Dictionary.writeDictionary); the dictionary."""
    import cv2

    d = cv2.aruco.extendDictionary(markers, bits, randomSeed=seed)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    if name:
        d.writeDictionary(fs, name)
    else:
        d.writeDictionary(fs)
    fs.release()
    return d
