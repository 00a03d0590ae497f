#!/usr/bin/env python3
"""Shrinks a folder of labelled pairs in the MiddEval3 layout (FRAME/im0.png, im1.png, disp0GT.pfm with
inf = unknown, calib.txt), as scripts/make_teacher_labels.sh writes them, by an integer factor: the views by
area averaging, the labels by block: a block's label is the mean of its pixels' disparities times 1/factor,
kept only where every pixel of the block is labelled and they span at most 1 px (a depth edge or a hole in
the block leaves it unknown, so no label is invented). For training the live model at its matching scale
(stereo_depth.launch matches at half the input size).

usage: scale_labels.py IN_DIR OUT_DIR [--factor 2]
"""
import argparse
import os
import sys

import cv2
import numpy as np

from pfm import read_pfm, write_pfm


def shrink_labels(disparity, factor):
    h, w = (disparity.shape[0] // factor) * factor, (disparity.shape[1] // factor) * factor
    blocks = disparity[:h, :w].reshape(h // factor, factor, w // factor, factor).transpose(0, 2, 1, 3)
    blocks = blocks.reshape(h // factor, w // factor, factor * factor)
    known = np.all(np.isfinite(blocks), axis=2)
    with np.errstate(invalid='ignore'):
        spread = np.where(known, blocks.max(axis=2) - blocks.min(axis=2), np.inf)
        mean = np.where(known, blocks.mean(axis=2), np.inf)
    return np.where(known & (spread <= 1.0), mean / factor, np.inf).astype(np.float32)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('input')
    p.add_argument('output')
    p.add_argument('--factor', type=int, default=2)
    a = p.parse_args()
    if a.factor < 1:
        sys.exit('scale_labels.py: --factor must be at least 1, got %d' % a.factor)
    frames = sorted(d for d in os.listdir(a.input) if os.path.isfile(os.path.join(a.input, d, 'disp0GT.pfm')))
    if not frames:
        sys.exit('scale_labels.py: no FRAME/disp0GT.pfm under %s' % a.input)
    for frame in frames:
        src, dst = os.path.join(a.input, frame), os.path.join(a.output, frame)
        os.makedirs(dst, exist_ok=True)
        labels = shrink_labels(read_pfm(os.path.join(src, 'disp0GT.pfm')), a.factor)
        h, w = labels.shape
        for view in ('im0.png', 'im1.png'):
            image = cv2.imread(os.path.join(src, view), cv2.IMREAD_UNCHANGED)
            if image is None:
                sys.exit('scale_labels.py: cannot read %s' % os.path.join(src, view))
            image = image[:h * a.factor, :w * a.factor]
            cv2.imwrite(os.path.join(dst, view), cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA))
        write_pfm(os.path.join(dst, 'disp0GT.pfm'), labels)
        ndisp = 256
        with open(os.path.join(src, 'calib.txt')) as f:
            for line in f:
                if line.startswith('ndisp='):
                    ndisp = int(line.split('=')[1])
        with open(os.path.join(dst, 'calib.txt'), 'w') as f:
            f.write('width=%d\nheight=%d\nndisp=%d\n' % (w, h, max(1, ndisp // a.factor)))
        print('%s: %dx%d, %.1f %% of pixels labelled' % (dst, w, h, 100 * np.isfinite(labels).mean()))


if __name__ == '__main__':
    main()
