#!/usr/bin/python3
"""demo.launch end to end on a real pair: depth of the Aloe pair against its ground truth; depth_snapshot's files."""
import os
import sys
import unittest

import cv2
import numpy as np
import rospy
import rostest
from sensor_msgs.msg import Image

import depth_accuracy as accuracy
import stereo_test_utils as u

MODEL = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'models', 'mlg_stereo_default.safetensors')
# demo.launch's calibration of the full-size Middlebury 2006 pair: Z = f B / (d_gt + 270).
FX, BASELINE, DOFFS = accuracy.FX, accuracy.BASELINE, accuracy.DOFFS


def read_pfm(path):
    with open(path, 'rb') as f:
        kind = f.readline().strip()
        width, height = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), '<f4' if scale < 0 else '>f4')
    channels = 3 if kind == b'PF' else 1
    return np.flipud(data.reshape(height, width, channels)[:, :, 0] if channels == 1 else data.reshape(height, width, 3))


def ply_vertex_count(path):
    with open(path, 'rb') as f:
        for line in f:
            if line.startswith(b'element vertex'):
                return int(line.split()[2])
            if line.startswith(b'end_header'):
                return None


class DemoLaunch(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('demo_test')
        cls.data = rospy.get_param('~data')
        cls.snapshot = rospy.get_param('~snapshot')
        cls.depth = u.Collector('/stereo/depth/image_rect', Image)

    def setUp(self):
        if not os.path.isfile(os.path.join(self.data, 'aloeL.jpg')):
            self.skipTest('%s/aloeL.jpg is absent: install opencv-doc (scripts/install_deps.sh)' % self.data)
        if not os.path.isfile(MODEL):
            self.skipTest('%s is absent: demo.launch runs the shipped model' % MODEL)

    def first_depth(self):
        self.assertTrue(u.wait_until(lambda: self.depth.first() is not None, 300), 'demo.launch published no depth')
        return u.depth_array(self.depth.first()).astype(np.float64)

    def test_depth_matches_the_ground_truth(self):
        z = self.first_depth()
        gt = cv2.imread(os.path.join(self.data, 'aloeGT.png'), cv2.IMREAD_UNCHANGED).astype(np.float64)
        self.assertEqual(z.shape, gt.shape, 'depth must come at the input resolution')
        # Thresholds and the figures that justify them: depth_accuracy.py; depth_accuracy_test.py shows that a
        # constant or shifted disparity fails them (a missed input_scale or cx offset fails them by far).
        figures = accuracy.score(z, gt, FX, BASELINE, DOFFS)
        line = accuracy.describe(figures)
        sys.stderr.write('demo_launch accuracy on Aloe: %s\n' % line)
        rospy.loginfo('accuracy on Aloe: %s', line)
        self.assertEqual(accuracy.failures(figures), [], line)

    def test_snapshot_files_hold_the_published_frame(self):
        names = ['disparity.pfm', 'disparity_color.png', 'depth.pfm', 'cloud.ply']
        paths = [os.path.join(self.snapshot, n) for n in names]
        self.assertTrue(u.wait_until(lambda: all(os.path.isfile(p) for p in paths), 300),
                        'depth_snapshot wrote no files into %s' % self.snapshot)
        rospy.sleep(2.0)  # the last file is complete once the tool has exited
        z_file = read_pfm(paths[2])
        z_msg = self.first_depth()
        self.assertEqual(z_file.shape, z_msg.shape)
        both = np.isfinite(z_file) & np.isfinite(z_msg)
        self.assertTrue(np.array_equal(np.isfinite(z_file), np.isfinite(z_msg)), 'same pair, same valid pixels')
        np.testing.assert_allclose(z_file[both], z_msg[both], rtol=1e-4)
        self.assertEqual(ply_vertex_count(paths[3]), int(both.sum()), 'one cloud point per pixel with depth')
        d = read_pfm(paths[0])
        self.assertGreater(np.nanmin(np.where(np.isfinite(d), d, np.nan)), 0.0, 'Aloe has positive disparities')


if __name__ == '__main__':
    rostest.rosrun('mlg_stereo', 'demo_launch', DemoLaunch)
