#!/usr/bin/python3
"""depth_accuracy's check (the one demo_launch applies to the node's depth of Aloe) on stand-in backend outputs.

Depth maps built from aloeGT.png with demo.launch's calibration: the ground truth itself and a realistic
output (the ground truth with sub-pixel noise, outliers and holes, like the node's) pass; a constant disparity
and shifted or scaled ones fail. No ROS, no network: ctest runs it as demo_accuracy_check.
Usage: depth_accuracy_test.py [DATA_DIR]   (default: opencv-doc's examples/data; exits 77, a skip, without it)
"""
import os
import sys
import unittest
import xml.etree.ElementTree as ET

import numpy as np

try:
    import cv2
except ImportError:  # reported as a skip below (exit status 77, ctest's SKIP_RETURN_CODE)
    cv2 = None

SKIP = 77
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import depth_accuracy as accuracy  # noqa: E402

DATA = '/usr/share/doc/opencv-doc/examples/data'
DEMO_LAUNCH = os.path.join(HERE, '..', '..', 'launch', 'demo.launch')


def realistic(gt, seed=7):
    """The ground truth as a good backend sees it, with about the node's figures on Aloe (median |e| 0.41 px,
    86 % within 2 px, 96 % with depth): 0.6 px noise, 13 % wrong by 5..40 px, 4 % without depth."""
    rng = np.random.RandomState(seed)
    d = gt + rng.normal(0.0, 0.6, gt.shape)
    wrong = rng.rand(*gt.shape) < 0.13
    d[wrong] += rng.uniform(5.0, 40.0, gt.shape)[wrong] * rng.choice([-1.0, 1.0], gt.shape)[wrong]
    z = accuracy.depth_from_disparity(d)
    z[rng.rand(*gt.shape) < 0.04] = np.nan
    return d, z


class StandIns(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        path = os.path.join(DATA, 'aloeGT.png')
        gt = cv2.imread(path, cv2.IMREAD_UNCHANGED)
        if gt is None:
            raise unittest.SkipTest('%s is absent: install opencv-doc (scripts/install_deps.sh)' % path)
        cls.gt = gt.astype(np.float64)
        cls.known = cls.gt > 0
        cls.median = float(np.median(cls.gt[cls.known]))

    def failures_of(self, name, depth):
        figures = accuracy.score(depth, self.gt)
        failed = accuracy.failures(figures)
        sys.stdout.write('%-28s %-60s %s\n' % (name, ','.join(failed) or 'passes', accuracy.describe(figures)))
        return failed

    def assert_passes(self, name, depth):
        self.assertEqual(self.failures_of(name, depth), [], name + ' must pass')

    def assert_fails(self, name, depth, at_least):
        failed = self.failures_of(name, depth)
        missing = [c for c in at_least if c not in failed]
        self.assertEqual(missing, [], '%s must fail %s; it fails %s' % (name, at_least, failed))
        self.assertGreaterEqual(len(failed), 2, name + ' must fail clearly (two checks or more)')

    def test_the_launch_has_the_calibration_of_the_check(self):
        args = {a.get('name'): a.get('default') for a in ET.parse(DEMO_LAUNCH).getroot().iter('arg')}
        self.assertEqual(float(args['fx']), accuracy.FX)
        self.assertEqual(float(args['baseline']), accuracy.BASELINE)
        self.assertEqual(float(args['cx_right']) - float(args['cx_left']), accuracy.DOFFS)

    def test_the_ground_truth_passes(self):
        self.assert_passes('ground truth', accuracy.depth_from_disparity(self.gt))

    def test_a_realistic_output_passes(self):
        self.assert_passes('realistic (noise, outliers)', realistic(self.gt)[1])

    def test_a_constant_disparity_fails(self):
        for name, value in (('constant: the GT median', self.median), ('constant: GT median + 0.5', self.median + 0.5)):
            depth = accuracy.depth_from_disparity(np.full(self.gt.shape, value))
            self.assert_fails(name, depth, ['median_abs_px', 'within_2px', 'median_rel', 'within_5pct'])

    def test_a_shifted_disparity_fails(self):
        d_real = realistic(self.gt)[0]
        for shift in (3.0, -3.0):
            self.assert_fails('ground truth %+g px' % shift, accuracy.depth_from_disparity(self.gt + shift),
                              ['median_abs_px', 'abs_median_px', 'within_2px', 'median_rel'])
        for shift in (3.0, -3.0, 2.0):
            self.assert_fails('realistic %+g px' % shift, accuracy.depth_from_disparity(d_real + shift),
                              ['median_abs_px', 'abs_median_px'])

    def test_a_scaled_disparity_or_depth_fails(self):
        for factor in (1.05, 0.95):
            self.assert_fails('ground truth x %g' % factor, accuracy.depth_from_disparity(self.gt * factor),
                              ['median_abs_px', 'abs_median_px', 'within_2px'])
        # Focal length or baseline 5 % off.
        self.assert_fails('depth x 1.05', accuracy.depth_from_disparity(self.gt) * 1.05,
                          ['median_abs_px', 'abs_median_px', 'within_2px', 'median_rel', 'within_5pct'])

    def test_missed_scale_or_offset_fails(self):
        # input_scale not undone (disparity of the half-size images), the cx offset left out of the depth.
        self.assert_fails('half disparity', accuracy.depth_from_disparity(self.gt / 2), ['median_abs_px', 'median_rel'])
        self.assert_fails('no cx offset', accuracy.depth_from_disparity(self.gt, doffs=0.0),
                          ['median_abs_px', 'median_rel'])

    def test_no_depth_fails(self):
        self.assert_fails('no depth', np.full(self.gt.shape, np.nan), ['valid', 'median_abs_px'])
        z = accuracy.depth_from_disparity(self.gt)
        z[:, : z.shape[1] // 5] = np.nan  # a fifth of the image without depth
        self.assertIn('valid', self.failures_of('a fifth without depth', z))


if __name__ == '__main__':
    if len(sys.argv) > 1 and not sys.argv[1].startswith('-'):
        DATA = sys.argv.pop(1)
    if cv2 is None:
        print('skipped: no cv2 for %s (apt-get install python3-opencv)' % sys.executable)
        sys.exit(SKIP)
    if not os.path.isfile(os.path.join(DATA, 'aloeGT.png')):
        print('skipped: %s/aloeGT.png is absent (apt-get install opencv-doc)' % DATA)
        sys.exit(SKIP)
    unittest.main(verbosity=2)
