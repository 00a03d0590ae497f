#!/usr/bin/python3
"""depth_image_proc/point_cloud_xyz on our depth gives our points2: the depth and its camera_info agree."""
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import PointCloud2

import stereo_test_utils as u

W, H = 160, 120
FX, B, CX, CY = 100.0, 0.1, 80.0, 60.0  # f * B = 10 px m
NS = '/stereo'


def xyz_of(msg):
    """x, y, z float32 H x W x 3 of an organised cloud, whatever its other fields."""
    offsets = {f.name: f.offset for f in msg.fields}
    raw = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.width, msg.point_step)
    return np.stack([raw[:, :, offsets[a]:offsets[a] + 4].copy().view(np.float32)[:, :, 0] for a in 'xyz'], axis=2)


class DepthImageProcConsumer(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('depth_image_proc_consumer_test')
        cls.inputs = u.StereoInput(NS)
        cls.ours = u.Collector(NS + '/points2', PointCloud2)
        cls.theirs = u.Collector(NS + '/depth_image_proc/points', PointCloud2)
        assert cls.inputs.wait_connected(30), 'the nodelet never subscribed to its inputs'

    def test_point_cloud_xyz_equals_points2(self):
        # Left half: a plane at 1 m (d = 10); right half: 5 m (d = 2), beyond max_depth = 2 m: +Inf depth.
        near_l, near_r = u.plane_pair(H, W, 10, seed=3)
        far_l, far_r = u.plane_pair(H, W, 2, seed=4)
        left = np.hstack([near_l[:, :W // 2], far_l[:, W // 2:]])
        right = np.hstack([near_r[:, :W // 2], far_r[:, W // 2:]])
        make = lambda stamp: u.Pair(left, right, FX, CX, CX, CY, B, stamp)
        pair, ours = u.publish_until(self.inputs, make, self.ours, timeout=30)
        self.assertIsNotNone(pair, 'no points2')
        theirs = self.theirs.wait(pair.left.header.stamp, 10)
        self.assertIsNotNone(theirs, 'depth_image_proc published no cloud for our depth')
        self.assertEqual(theirs.header.frame_id, ours.header.frame_id)
        a, b = xyz_of(ours), xyz_of(theirs)
        self.assertEqual(a.shape, b.shape)
        fa, fb = np.isfinite(a[:, :, 2]), np.isfinite(b[:, :, 2])
        self.assertTrue(np.array_equal(fa, fb), 'the two clouds have points at different pixels')
        self.assertGreater(fa[:, 20:W // 2 - 10].mean(), 0.8, 'the near plane must give points')
        self.assertLess(fa[:, W // 2 + 10:].mean(), 0.05, 'beyond max_depth there must be no point')
        self.assertLess(np.abs(a[fa] - b[fb]).max(), 1e-3, 'the clouds differ by more than 1 mm')
        self.assertLess(abs(np.median(a[:, :, 2][fa]) - 1.0), 0.02)


if __name__ == '__main__':
    rostest.rosrun('mlg_stereo', 'depth_image_proc_consumer', DepthImageProcConsumer)
