#!/usr/bin/python3
"""Disparity, depth, camera_info, points2 and confidence of synthetic planes against hand-computed truth."""
import math
import unittest

import dynamic_reconfigure.client
import numpy as np
import rospy
import rostest
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from stereo_msgs.msg import DisparityImage

import stereo_test_utils as u

W, H = 160, 120
FX, B, CY = 100.0, 0.1, 60.0  # f * B = 10 px m
NS = '/stereo'


class SyntheticGeometry(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('synthetic_geometry_test')
        cls.inputs = u.StereoInput(NS)
        cls.disparity = u.Collector(NS + '/disparity', DisparityImage)
        cls.depth = u.Collector(NS + '/depth/image_rect', Image)
        cls.depth_info = u.Collector(NS + '/depth/camera_info', CameraInfo)
        cls.points = u.Collector(NS + '/points2', PointCloud2)
        cls.confidence = u.Collector(NS + '/confidence', Image)
        cls.disparity_image = u.Collector(NS + '/disparity_image', Image)
        cls.depth_mm = u.Collector('/stereo_mm/depth/image_rect', Image)
        assert cls.inputs.wait_connected(30), 'the nodelet never subscribed to its inputs'

    def run_case(self, d_raw, cx_left, cx_right, encoding='mono8'):
        """Publishes the plane until every output came back for one stamp; returns (pair, outputs)."""
        left, right = u.plane_pair(H, W, d_raw)
        if encoding == 'rgb8':
            left = np.dstack([left, left // 2, 255 - left])
            right = np.dstack([right, right // 2, 255 - right])
        make = lambda stamp: u.Pair(left, right, FX, cx_left, cx_right, CY, B, stamp, encoding)
        pair, disp = u.publish_until(self.inputs, make, self.disparity, timeout=30)
        self.assertIsNotNone(pair, 'no disparity output')
        stamp = pair.left.header.stamp
        outs = {'disparity': disp}
        for name in ('depth', 'depth_info', 'points', 'confidence', 'disparity_image'):
            outs[name] = getattr(self, name).wait(stamp, 10)
            self.assertIsNotNone(outs[name], 'no %s output for stamp %s' % (name, stamp))
        for name, msg in outs.items():
            self.assertEqual(msg.header.stamp, stamp, name)
            self.assertEqual(msg.header.frame_id, u.FRAME, name)
        return pair, left, outs

    def check_plane(self, outs, left, d_expected, cx_left, cx_right, z_true, max_range=64):
        doffs = cx_left - cx_right
        dmsg = outs['disparity']
        self.assertEqual(dmsg.image.encoding, '32FC1')
        self.assertEqual((dmsg.image.width, dmsg.image.height), (W, H))
        self.assertEqual(dmsg.image.header.stamp, dmsg.header.stamp)
        self.assertAlmostEqual(dmsg.f, FX, places=3)
        self.assertAlmostEqual(dmsg.T, B, places=5)
        self.assertAlmostEqual(dmsg.min_disparity, -doffs, places=4)
        self.assertAlmostEqual(dmsg.max_disparity, max_range - doffs, places=4)
        self.assertAlmostEqual(dmsg.delta_d, 1.0 / 16, places=6)

        d = u.disparity_array(dmsg)
        valid = d >= dmsg.min_disparity
        self.assertTrue(np.all(d[~valid] < dmsg.min_disparity))
        core = valid[10:H - 10, max_range + 8:W - 8]
        self.assertGreater(core.mean(), 0.8, 'too few valid pixels on a textured plane')
        self.assertLess(abs(np.median(d[valid]) - d_expected), 0.25, 'disparity must be x_l - x_r - (cx_l - cx_r)')
        vw = dmsg.valid_window
        self.assertTrue(0 < vw.width <= W and 0 < vw.height <= H)
        self.assertLessEqual(vw.x_offset + vw.width, W)
        self.assertLessEqual(vw.y_offset + vw.height, H)
        ys, xs = np.nonzero(valid)
        self.assertEqual((vw.x_offset, vw.y_offset), (xs.min(), ys.min()))

        z = u.depth_array(outs['depth'])
        self.assertEqual(outs['depth'].encoding, '32FC1')
        self.assertTrue(np.array_equal(np.isfinite(z), valid), 'depth and disparity validity differ')
        self.assertLess(abs(np.median(z[valid]) - z_true) / z_true, 0.01)
        np.testing.assert_allclose(z[valid], FX * B / d[valid], rtol=1e-4)  # Z = f T / d of the message itself

        info = outs['depth_info']
        self.assertEqual((info.width, info.height), (W, H))
        self.assertEqual(list(info.P), list(self.pair.left_info.P))
        self.assertEqual(list(info.K), list(self.pair.left_info.K))

        cloud = outs['points']
        self.assertEqual((cloud.width, cloud.height), (W, H))
        self.assertFalse(cloud.is_dense)
        self.assertEqual(cloud.point_step, 32)
        self.assertEqual([f.name for f in cloud.fields], ['x', 'y', 'z', 'rgb'])
        xyz, rgb = u.cloud_arrays(cloud)
        self.assertTrue(np.array_equal(np.isfinite(xyz[:, :, 2]), valid))
        vs, us = np.nonzero(valid)
        pick = np.linspace(0, len(us) - 1, 25).astype(int)
        for v, uu in zip(vs[pick], us[pick]):
            zt = z[v, uu]
            self.assertAlmostEqual(xyz[v, uu, 2], zt, places=5)
            self.assertAlmostEqual(xyz[v, uu, 0], (uu - cx_left) * zt / FX, places=5)
            self.assertAlmostEqual(xyz[v, uu, 1], (v - CY) * zt / FX, places=5)
            self.assertLess(abs(zt - z_true) / z_true, 0.05)
        self.check_colour(rgb, left, valid)

        conf = u.float_array(outs['confidence'])
        self.assertEqual(outs['confidence'].encoding, '32FC1')
        self.assertTrue(np.all((conf >= 0) & (conf <= 1)))

        # The plain-image copy for viewers: the message's disparity where valid, NaN elsewhere.
        dimg = u.float_array(outs['disparity_image'])
        self.assertEqual(outs['disparity_image'].encoding, '32FC1')
        np.testing.assert_array_equal(dimg[valid], d[valid])
        self.assertTrue(np.all(np.isnan(dimg[~valid])))

    def check_colour(self, rgb, left, valid):
        expected = np.dstack([left] * 3) if left.ndim == 2 else left
        self.assertTrue(np.array_equal(rgb[valid], expected[valid]), 'cloud colour is not the left image')

    def test_1_plane_equal_principal_points(self):
        self.pair, left, outs = self.run_case(20, 80.0, 80.0)
        self.check_plane(outs, left, 20.0, 80.0, 80.0, FX * B / 20)

    def test_2_plane_cx_offset_applied_once(self):
        # cx_l - cx_r = 8: raw shift 18 px, DisparityImage d = 10, Z = fB / 10 = 1 m (0.556 m if ignored).
        self.pair, left, outs = self.run_case(18, 84.0, 76.0)
        self.check_plane(outs, left, 10.0, 84.0, 76.0, 1.0)

    def test_3_rgb_input_colours_the_cloud(self):
        self.pair, left, outs = self.run_case(20, 80.0, 80.0, encoding='rgb8')
        valid = u.disparity_array(outs['disparity']) >= outs['disparity'].min_disparity
        self.check_colour(u.cloud_arrays(outs['points'])[1], left, valid)

    def test_4_depth_16uc1_millimetres(self):
        left, right = u.plane_pair(H, W, 20)
        make = lambda stamp: u.Pair(left, right, FX, 80.0, 80.0, CY, B, stamp)
        pair, msg = u.publish_until(self.inputs, make, self.depth_mm, timeout=30)
        self.assertIsNotNone(msg)
        self.assertEqual(msg.encoding, '16UC1')
        mm = u.depth_array(msg)
        self.assertGreater((mm > 0).mean(), 0.4)
        self.assertLess(abs(np.median(mm[mm > 0]) - 500), 5)

    def test_5_input_scale_keeps_input_resolution_and_calibration(self):
        client = dynamic_reconfigure.client.Client(NS + '/stereo_depth', timeout=20)
        client.update_configuration({'input_scale': 0.5, 'max_disparity': 64})
        try:
            self.pair, left, outs = self.run_case(20, 80.0, 80.0)
            dmsg = outs['disparity']
            self.assertEqual((dmsg.image.width, dmsg.image.height), (W, H))
            self.assertAlmostEqual(dmsg.max_disparity, 64.0, places=3)  # 64 input px = 32 matcher px x W_in / W_net
            self.assertAlmostEqual(dmsg.delta_d, 2.0 / 16, places=6)
            d = u.disparity_array(dmsg)
            valid = d >= dmsg.min_disparity
            self.assertLess(abs(np.median(d[valid]) - 20.0), 0.6)
            z = u.depth_array(outs['depth'])
            self.assertLess(abs(np.median(z[np.isfinite(z)]) - 0.5) / 0.5, 0.03)
            self.assertEqual(list(outs['depth_info'].K), list(self.pair.left_info.K))
            self.assertEqual((outs['points'].width, outs['points'].height), (W, H))
        finally:
            client.update_configuration({'input_scale': 1.0, 'max_disparity': 64})


if __name__ == '__main__':
    rostest.rosrun('mlg_stereo', 'synthetic_geometry', SyntheticGeometry)
