"""One-channel PFM files (Middlebury's disparity format: bottom row first, little-endian when the scale is
negative) for the scripts in this folder: `from pfm import read_pfm, write_pfm` (the folder is on sys.path
when a script here runs; a `python3 -` block run from the repository root inserts 'scripts' first)."""
import sys

import numpy as np


def read_pfm(path):
    """The image top row first, float32; exits naming the file when it is not a one-channel PFM."""
    with open(path, 'rb') as f:
        if f.readline().strip() != b'Pf':
            sys.exit('%s is not a one-channel PFM' % path)
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype='<f4' if scale < 0 else '>f4').reshape(h, w)
    return np.flipud(data).astype(np.float32)


def write_pfm(path, image):
    """Little-endian, bottom row first; inf or NaN stay as they are (MiddEval3: inf = unknown)."""
    h, w = image.shape
    with open(path, 'wb') as f:
        f.write(b'Pf\n%d %d\n-1.0\n' % (w, h))
        f.write(np.flipud(image).astype('<f4').tobytes())
