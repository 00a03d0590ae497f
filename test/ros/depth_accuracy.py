"""Accuracy of a metric depth map of the Middlebury 2006 Aloe pair against its ground truth (numpy only).

demo_launch_test.py scores the node's published depth with it; depth_accuracy_test.py feeds it stand-in
backend outputs (the ground truth, constant and shifted disparities) and checks which pass and which fail.

The check works in disparity pixels as well as in depth: Aloe's disparities (43..211 px in aloeGT.png) sit on
top of a 270 px principal-point offset, so a depth error is a disparity error divided by 313..481 px and looks
small. A constant disparity over the whole pair (the ground truth's median) is only 3.0 % off in median depth,
and the ground truth + 3 px only 0.9 %, but they are 10.0 px and 3.0 px off in median disparity.
"""
import numpy as np

# demo.launch's calibration of the full-size pair: fx = 3740 px, baseline 0.160 m, cx_right - cx_left = 270 px
# (911 - 641); a ground-truth disparity d of aloeGT.png has depth Z = fx B / (d + 270).
FX, BASELINE, DOFFS = 3740.0, 0.160, 270.0

# Thresholds, from the figures of the real node (the shipped model, demo.launch's settings, refinement on;
# demo_launch rostest on 2 CPU cores; two runs gave identical figures) and of stand-ins built from the ground
# truth (depth_accuracy_test.py). Each bad stand-in fails at least two checks, the node passes each by a margin.
#                       node    GT median   GT+3px   GT-3px   GT*1.05   depth*1.05
# valid               0.957      1          1        1        1         1
# median |e| px       0.41      10.0        3.0      3.0      2.95     15.7
# median e px        +0.21       0.0        3.0     -3.0      2.95    -15.7
# |e| < 2 px          0.862      0.064      0        0        0         0
# median rel. depth   0.12 %     3.0 %      0.90 %   0.92 %   0.89 %    5.0 %
# rel. depth < 5 %    0.929      0.693      1        1        1         0.17
# (e: disparity from the depth minus the ground truth, over the pixels with ground truth and depth.)
THRESHOLDS = {
    'valid': ('>=', 0.90),             # node 0.957 (occluded borders give no depth)
    'median_abs_px': ('<=', 1.0),      # node 0.41; a 1 px error everywhere fails, a 3 px shift 3x over
    'abs_median_px': ('<=', 0.75),     # node +0.21: a systematic shift of either sign
    'within_2px': ('>=', 0.75),        # node 0.862 (the rest: occlusions, the thin leaves); constant 0.064
    'median_rel': ('<=', 0.005),       # node 0.0012; constant 0.030, GT+3 px 0.0090
    'within_5pct': ('>=', 0.85),       # node 0.929; constant 0.693
}


def depth_from_disparity(disparity, fx=FX, baseline=BASELINE, doffs=DOFFS):
    """Depth in metres of ground-truth-style disparities (image disparity without the offset); inf at -doffs."""
    with np.errstate(divide='ignore'):
        return fx * baseline / (np.asarray(disparity, np.float64) + doffs)


def disparity_from_depth(depth, fx=FX, baseline=BASELINE, doffs=DOFFS):
    """The inverse of depth_from_disparity; NaN where the depth is not a positive finite number."""
    z = np.asarray(depth, np.float64)
    ok = np.isfinite(z) & (z > 0)
    out = np.full(z.shape, np.nan)
    out[ok] = fx * baseline / z[ok] - doffs
    return out


def score(depth, gt_disparity, fx=FX, baseline=BASELINE, doffs=DOFFS):
    """Figures of `depth` (metres, NaN or 0 = none) over the pixels where `gt_disparity` is known (> 0)."""
    depth = np.asarray(depth, np.float64)
    gt = np.asarray(gt_disparity, np.float64)
    if depth.shape != gt.shape:
        raise ValueError('depth %s and ground truth %s differ in size' % (depth.shape, gt.shape))
    known = gt > 0
    z = depth[known]
    valid = np.isfinite(z) & (z > 0)
    if not valid.any():
        return {'valid': 0.0, 'median_abs_px': np.inf, 'abs_median_px': np.inf, 'median_px': np.nan,
                'within_2px': 0.0, 'median_rel': np.inf, 'within_5pct': 0.0}
    z = z[valid]
    d_true = gt[known][valid]
    z_true = depth_from_disparity(d_true, fx, baseline, doffs)
    err = (fx * baseline / z - doffs) - d_true
    rel = np.abs(z - z_true) / z_true
    median_px = float(np.median(err))
    return {
        'valid': float(valid.mean()),
        'median_abs_px': float(np.median(np.abs(err))),
        'median_px': median_px,
        'abs_median_px': abs(median_px),
        'within_2px': float((np.abs(err) < 2.0).mean()),
        'median_rel': float(np.median(rel)),
        'within_5pct': float((rel < 0.05).mean()),
    }


def failures(figures, thresholds=THRESHOLDS):
    """The names of the checks that `figures` fail (empty: the depth passes)."""
    bad = []
    for name, (op, limit) in thresholds.items():
        value = figures[name]
        ok = value >= limit if op == '>=' else value <= limit
        if not ok:  # NaN fails too
            bad.append(name)
    return bad


def describe(figures, thresholds=THRESHOLDS):
    """One line with every figure and its threshold, for logs and assertion messages."""
    parts = ['%s %.4g (%s %.4g)' % (n, figures[n], op, lim) for n, (op, lim) in thresholds.items()]
    return '; '.join(parts) + '; median error %+.3f px' % figures['median_px']
