"""Helpers shared by the rostest nodes: synthetic stereo pairs, message packing, output collection."""
import threading
import time

import cv2
import numpy as np
import rospy
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from stereo_msgs.msg import DisparityImage

FRAME = 'stereo_left_optical'


def texture(height, width, seed=1):
    """Random blobs about 2 px wide: enough texture for SGBM to match exactly at integer shifts."""
    rng = np.random.RandomState(seed)
    small = rng.randint(0, 256, (height // 2 + 1, width // 2 + 1)).astype(np.uint8)
    return cv2.resize(small, (width, height), interpolation=cv2.INTER_LINEAR)


def plane_pair(height, width, d_raw, seed=1):
    """Fronto-parallel plane: left[x] = right[x - d_raw], i.e. x_r = x_l - d_raw everywhere."""
    tex = texture(height, width + d_raw, seed)
    return tex[:, :width].copy(), tex[:, d_raw:d_raw + width].copy()


def image_msg(array, encoding, stamp, frame=FRAME):
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.height, msg.width = array.shape[:2]
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = array.strides[0]
    msg.data = np.ascontiguousarray(array).tobytes()
    return msg


def info_msg(width, height, fx, cx, cy, tx, stamp, frame=FRAME, fy=None):
    fy = fx if fy is None else fy
    msg = CameraInfo()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.width, msg.height = width, height
    msg.distortion_model = 'plumb_bob'
    msg.D = [0.0] * 5
    msg.K = [fx, 0, cx, 0, fy, cy, 0, 0, 1]
    msg.R = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    msg.P = [fx, 0, cx, tx, 0, fy, cy, 0, 0, 0, 1, 0]
    return msg


class StereoInput(object):
    """Publishes the four inputs under `ns` (left/image_rect, left/camera_info, right/...)."""

    def __init__(self, ns):
        self.pubs = {
            'li': rospy.Publisher(ns + '/left/image_rect', Image, queue_size=5),
            'lc': rospy.Publisher(ns + '/left/camera_info', CameraInfo, queue_size=5),
            'ri': rospy.Publisher(ns + '/right/image_rect', Image, queue_size=5),
            'rc': rospy.Publisher(ns + '/right/camera_info', CameraInfo, queue_size=5),
        }

    def connections(self):
        return min(p.get_num_connections() for p in self.pubs.values())

    def wait_connected(self, timeout=15.0):
        return wait_until(lambda: self.connections() > 0, timeout)

    def publish(self, li=None, lc=None, ri=None, rc=None):
        for key, msg in (('lc', lc), ('rc', rc), ('li', li), ('ri', ri)):
            if msg is not None:
                self.pubs[key].publish(msg)


class Pair(object):
    """A complete synthetic input set; fields can be spoiled before publishing."""

    def __init__(self, left, right, fx, cx_left, cx_right, cy, baseline, stamp, encoding='mono8'):
        h, w = left.shape[:2]
        self.left = image_msg(left, encoding, stamp)
        self.right = image_msg(right, encoding, stamp)
        self.left_info = info_msg(w, h, fx, cx_left, cy, 0.0, stamp)
        self.right_info = info_msg(w, h, fx, cx_right, cy, -fx * baseline, stamp)

    def publish(self, inputs):
        inputs.publish(self.left, self.left_info, self.right, self.right_info)


def wait_until(predicate, timeout, period=0.05):
    end = time.time() + timeout
    while time.time() < end and not rospy.is_shutdown():
        if predicate():
            return True
        time.sleep(period)
    return predicate()


class Collector(object):
    """Keeps every message of one output topic, by stamp."""

    def __init__(self, topic, msg_type):
        self.lock = threading.Lock()
        self.by_stamp = {}
        self.count = 0
        self.topic = topic
        self.msg_type = msg_type
        self.sub = rospy.Subscriber(topic, msg_type, self._cb, queue_size=20, buff_size=2 ** 26)

    def _cb(self, msg):
        with self.lock:
            self.by_stamp[msg.header.stamp] = msg
            self.count += 1

    def get(self, stamp):
        with self.lock:
            return self.by_stamp.get(stamp)

    def wait(self, stamp, timeout=15.0):
        wait_until(lambda: self.get(stamp) is not None, timeout)
        return self.get(stamp)

    def first(self):
        """The message with the earliest stamp, or None."""
        with self.lock:
            return self.by_stamp[min(self.by_stamp)] if self.by_stamp else None

    def stamps(self):
        with self.lock:
            return set(self.by_stamp.keys())

    def clear(self):
        with self.lock:
            self.by_stamp.clear()

    def close(self):
        self.sub.unregister()


def publish_until(inputs, make_pair, collector, timeout=20.0, period=0.3):
    """Publishes fresh pairs until one comes back on `collector`; returns (pair, output) or (None, None)."""
    end = time.time() + timeout
    while time.time() < end and not rospy.is_shutdown():
        pair = make_pair(rospy.Time.now())
        pair.publish(inputs)
        out = collector.wait(pair.left.header.stamp, period)
        if out is not None:
            return pair, out
    return None, None


class DiagnosticsWatch(object):
    """The latest key/value map of the status whose name contains `name` and whose task (the part after the
    updater's "node: " prefix) is `task`."""

    def __init__(self, name='stereo_depth', task='stereo_depth'):
        self.name = name
        self.task = task
        self.lock = threading.Lock()
        self.latest = None
        self.message = ''
        self.level = None
        self.sub = rospy.Subscriber('/diagnostics', DiagnosticArray, self._cb, queue_size=20)

    def _cb(self, msg):
        for status in msg.status:
            if self.name.lstrip('/') in status.name and status.name.split(': ')[-1] == self.task:
                with self.lock:
                    self.latest = {kv.key: kv.value for kv in status.values}
                    self.message = status.message
                    self.level = status.level

    def values(self):
        with self.lock:
            return dict(self.latest) if self.latest else None

    def wait_for(self, predicate, timeout=10.0):
        """Waits for a status for which predicate(values, message) holds; returns the values or None."""
        def ok():
            v = self.values()
            return v is not None and predicate(v, self.message)
        return self.values() if wait_until(ok, timeout) else None


class RosoutWatch(object):
    """Every /rosout line, for checks on what the node reported."""

    def __init__(self):
        self.lock = threading.Lock()
        self.lines = []
        self.sub = rospy.Subscriber('/rosout', Log, self._cb, queue_size=200)

    def _cb(self, msg):
        with self.lock:
            self.lines.append((msg.level, msg.msg))

    def find(self, *words, **kw):
        min_level = kw.get('min_level', Log.ERROR)
        with self.lock:
            for level, text in self.lines:
                if level >= min_level and all(w in text for w in words):
                    return text
        return None

    def wait_for(self, *words, **kw):
        timeout = kw.pop('timeout', 10.0)
        wait_until(lambda: self.find(*words, **kw) is not None, timeout)
        return self.find(*words, **kw)


def disparity_array(msg):
    img = msg.image
    return np.frombuffer(img.data, np.float32).reshape(img.height, img.step // 4)[:, :img.width]


def depth_array(msg):
    if msg.encoding == '16UC1':
        return np.frombuffer(msg.data, np.uint16).reshape(msg.height, msg.step // 2)[:, :msg.width]
    return np.frombuffer(msg.data, np.float32).reshape(msg.height, msg.step // 4)[:, :msg.width]


def float_array(msg):
    return np.frombuffer(msg.data, np.float32).reshape(msg.height, msg.step // 4)[:, :msg.width]


def cloud_arrays(msg):
    """(xyz float32 HxWx3, rgb uint8 HxWx3 in R, G, B order) of an organised x, y, z, rgb cloud."""
    offsets = {f.name: f.offset for f in msg.fields}
    raw = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.width, msg.point_step)
    xyz = np.stack([raw[:, :, offsets[a]:offsets[a] + 4].copy().view(np.float32)[:, :, 0] for a in 'xyz'], axis=2)
    rgb_bytes = raw[:, :, offsets['rgb']:offsets['rgb'] + 4]  # little endian 0x00RRGGBB -> B, G, R, 0
    rgb = np.stack([rgb_bytes[:, :, 2], rgb_bytes[:, :, 1], rgb_bytes[:, :, 0]], axis=2)
    return xyz, rgb
