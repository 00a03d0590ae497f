#!/usr/bin/python3
"""The trained default model through the node: metric depth and points of textured planes against truth."""
import os
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import Image, PointCloud2
from stereo_msgs.msg import DisparityImage

import stereo_test_utils as u

W, H = 160, 128
FX, B, CY = 100.0, 0.1, 64.0  # f * B = 10 px m
NS = '/stereo'
MODEL = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'models', 'mlg_stereo_default.safetensors')


class MlgGeometry(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('mlg_geometry_test')
        cls.shipped = os.path.isfile(MODEL)
        if not cls.shipped:
            return
        cls.inputs = u.StereoInput(NS)
        cls.disparity = u.Collector(NS + '/disparity', DisparityImage)
        cls.depth = u.Collector(NS + '/depth/image_rect', Image)
        cls.points = u.Collector(NS + '/points2', PointCloud2)
        cls.connected = cls.inputs.wait_connected(240)  # model load and warm-up first

    def setUp(self):
        if not self.shipped:
            self.skipTest('%s is absent (the shipped model was removed from this checkout)' % MODEL)
        self.assertTrue(self.connected, 'the nodelet never subscribed to its inputs')

    def run_plane(self, d_raw, cx_left, cx_right, z_true):
        left, right = u.plane_pair(H, W, d_raw)
        make = lambda stamp: u.Pair(left, right, FX, cx_left, cx_right, CY, B, stamp)
        pair, disp = u.publish_until(self.inputs, make, self.disparity, timeout=120, period=5.0)
        self.assertIsNotNone(pair, 'no disparity output')
        stamp = pair.left.header.stamp
        depth = self.depth.wait(stamp, 30)
        cloud = self.points.wait(stamp, 30)
        self.assertIsNotNone(depth)
        self.assertIsNotNone(cloud)
        for msg in (disp, depth, cloud):
            self.assertEqual(msg.header.stamp, stamp)
            self.assertEqual(msg.header.frame_id, u.FRAME)
        # Where the right view sees the plane (x >= d_raw) and away from the border rows.
        z = u.depth_array(depth)[8:H - 8, d_raw + 8:W - 8]
        valid = np.isfinite(z)
        self.assertGreater(valid.mean(), 0.9, 'the network must give depth on a textured plane')
        rel = np.abs(z[valid] - z_true) / z_true
        self.assertLess(abs(np.median(z[valid]) - z_true) / z_true, 0.03, 'median depth off the plane')
        self.assertGreater((rel < 0.10).mean(), 0.8, 'too few pixels within 10 % of the true depth')
        xyz, _ = u.cloud_arrays(cloud)
        v, x = H // 2, W // 2 + 20
        if np.isfinite(xyz[v, x, 2]):
            self.assertAlmostEqual(xyz[v, x, 0], (x - cx_left) * xyz[v, x, 2] / FX, places=4)
            self.assertLess(abs(xyz[v, x, 2] - z_true) / z_true, 0.10)

    def test_1_plane_at_half_a_metre(self):
        self.run_plane(20, 80.0, 80.0, FX * B / 20)

    def test_2_principal_point_offset_applied_once(self):
        # cx_l - cx_r = 8: raw shift 18 px, d = 10, Z = 1 m (0.556 m if the offset were ignored).
        self.run_plane(18, 84.0, 76.0, 1.0)


if __name__ == '__main__':
    rostest.rosrun('mlg_stereo', 'mlg_geometry', MlgGeometry)
