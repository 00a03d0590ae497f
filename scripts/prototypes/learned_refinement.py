#!/usr/bin/python3
"""Research prototype (issue 20), not part of the build or the tests: a learned full-resolution residual
refinement on top of the shipped default's output (docs/training.md, "A learned full-resolution refinement").

Trained on generated scenes (seeds 770001/770101, no selection or test seed) and, with SELF > 0, on the
unlabelled Karlsruhe frames 0-29 (photometric loss); judged on the selection set only: bad-2 % over all
ground-truth pixels / where SGBM answers, before and after, and Karlsruhe 30-39's photometric error.
Needs Debian's python3-torch, python3-opencv and python3-numpy (/usr/bin/python3), and the inputs that
learned_refinement_prep.sh writes.
Usage: [CH=32] [UNSHUFFLE=2] [SGBM_IN=1] [SELF=20] [MLG_DIR=mlg_norefine] /usr/bin/python3 learned_refinement.py STEPS [DIR (default /tmp/lr)]
       /usr/bin/python3 learned_refinement.py 0 DIR REFINER.pt   (Karlsruhe figures of a saved refiner)"""
import glob, os, sys, time
import numpy as np, cv2, torch, torch.nn as nn, torch.nn.functional as F

torch.set_num_threads(2)
torch.manual_seed(0)
np.random.seed(0)
ROOT = sys.argv[2] if len(sys.argv) > 2 else '/tmp/lr'
O = ROOT + '/out'
DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), '../../../shared/data')
OFFS = list(range(-4, 5))
CH = int(os.environ.get('CH', '32'))  # channels of the refiner's convolutions
SGBM_IN = os.environ.get('SGBM_IN') == '1'
MLG = os.environ.get('MLG_DIR', 'mlg')  # the default's outputs (mlg_norefine: --refine 0)
UNSHUFFLE = int(os.environ.get('UNSHUFFLE', '1'))  # convolutions on a grid this many times coarser (pixel unshuffle)
SELF = float(os.environ.get('SELF', '0'))  # weight of the photometric loss on Karlsruhe 0-29 (0 = none)  # variant: SGBM's disparity (relative to the estimate) as input


def read_pfm(path):
    with open(path, 'rb') as f:
        kind = f.readline().strip()
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.fromfile(f, '<f4' if scale < 0 else '>f4')
    ch = 3 if kind == b'PF' else 1
    return np.flipud(data.reshape(h, w, ch)[:, :, 0] if ch == 3 else data.reshape(h, w)).astype(np.float32)


def grey(path):
    im = cv2.imread(path, cv2.IMREAD_COLOR)
    return cv2.cvtColor(im, cv2.COLOR_BGR2GRAY).astype(np.float32) / 255.0


def features(L, R, d, s):
    """L, R: H x W grey [0,1]; d: H x W px (NaN -> 0); s: SGBM (NaN = hole). Returns C x H x W."""
    H, W = L.shape
    sgbm = []
    if SGBM_IN:
        has = np.isfinite(s) if s is not None else np.zeros_like(d, dtype=bool)
        s = s if s is not None else np.zeros_like(d)
        rel_s = np.where(has, np.clip(np.nan_to_num(s) - np.nan_to_num(d), -8, 8) / 8, 0).astype(np.float32)
        sgbm = [torch.from_numpy(rel_s)[None, None], torch.from_numpy(has.astype(np.float32))[None, None]]
    d = np.nan_to_num(d, nan=0.0)
    Lt = torch.from_numpy(L)[None, None]
    Rt = torch.from_numpy(R)[None, None]
    dt = torch.from_numpy(d)[None, None]
    xs = torch.arange(W, dtype=torch.float32).view(1, 1, 1, W).expand(1, 1, H, W)
    ys = torch.arange(H, dtype=torch.float32).view(1, 1, H, 1).expand(1, 1, H, W)
    costs, warped0 = [], None
    for o in OFFS:
        x = xs - dt - o
        grid = torch.stack([2 * x / (W - 1) - 1, 2 * ys / (H - 1) - 1], dim=-1)[:, 0]
        rw = F.grid_sample(Rt, grid, mode='bilinear', padding_mode='border', align_corners=True)
        if o == 0:
            warped0 = rw
        costs.append(F.avg_pool2d((Lt - rw).abs(), 3, 1, 1))
    rel = (dt - F.avg_pool2d(dt, 5, 1, 2)).clamp(-8, 8) / 8
    feats = torch.cat([Lt, warped0] + [c * 10 for c in costs] + [rel] + sgbm, dim=1)[0]
    return feats


class Refiner(nn.Module):
    def __init__(self, cin=3 + len(OFFS) + (2 if SGBM_IN else 0), ch=CH):
        super().__init__()
        u = UNSHUFFLE
        self.inp = nn.Conv2d(cin * u * u, ch, 3, 1, 1)
        self.blocks = nn.ModuleList([nn.Conv2d(ch, ch, 3, 1, dil, dilation=dil) for dil in (1, 2, 4, 8, 1, 1)])
        self.out = nn.Conv2d(ch, u * u, 3, 1, 1)

    def forward(self, x):
        u = UNSHUFFLE
        H, W = x.shape[-2:]
        if u > 1:  # pad to a multiple of u, fold u x u pixels into channels
            x = F.pixel_unshuffle(F.pad(x, (0, (-W) % u, 0, (-H) % u), mode='replicate'), u)
        h = F.leaky_relu(self.inp(x), 0.2)
        for b in self.blocks:
            h = h + F.leaky_relu(b(h), 0.2)
        r = self.out(h)
        if u > 1:
            r = F.pixel_shuffle(r, u)[..., :H, :W]
        return 4 * torch.tanh(r)


def load_seq(name, scene_dir):
    items = []
    for sdir in sorted(glob.glob(scene_dir + '/*/')):
        frame = os.path.basename(sdir.rstrip('/'))
        L, R = grey(sdir + 'im0.png'), grey(sdir + 'im1.png')
        gt = read_pfm(sdir + 'disp0GT.pfm')
        gt[~np.isfinite(gt)] = 0
        d = read_pfm(f'{O}/{name}/{MLG}/{frame}/disparity.pfm')
        s = read_pfm(f'{O}/{name}/sgbm/{frame}/disparity.pfm')
        items.append((frame, L, R, d, gt, s))
    return items


def load_pair(name, left, right, gt):
    d = read_pfm(f'{O}/{name}/{MLG}/disparity.pfm')
    s = read_pfm(f'{O}/{name}/sgbm/disparity.pfm')
    return [(name, grey(left), grey(right), d, gt, s)]


def selection():
    D = DATA
    sets = {'generated': load_seq('sel_gen', ROOT + '/sel_generated'),
            'full-size generated': load_seq('sel_full', ROOT + '/sel_full')}
    mb = []
    for name, scale in (('tsukuba', 16), ('venus', 8)):
        g = cv2.imread(f'{D}/middlebury2001/{name}/disp2.png', cv2.IMREAD_GRAYSCALE).astype(np.float32) / scale
        mb += load_pair('sel_' + name, f'{D}/middlebury2001/{name}/im2.png', f'{D}/middlebury2001/{name}/im6.png', g)
    sets['MB2001 tsukuba, venus'] = mb
    g = read_pfm(f'{D}/sceneflow_sample/disparity/left/A-0032-0006.pfm')
    sets['Scene Flow'] = load_pair('sel_sf', f'{D}/sceneflow_sample/RGB_cleanpass/left/A-0032-0006.png',
                                   f'{D}/sceneflow_sample/RGB_cleanpass/right/A-0032-0006.png', np.abs(g))
    return sets


def photometric_error(L, R, d):
    """Mean |L(x) - R(x - d)| in grey levels over pixels landing inside R (as eval's photometric error)."""
    H, W = L.shape
    xr = np.arange(W)[None, :] - d
    inside = np.isfinite(xr) & (xr >= 0) & (xr <= W - 1)
    x0 = np.clip(np.floor(np.nan_to_num(xr)), 0, W - 2).astype(int)
    a = np.clip(np.nan_to_num(xr) - x0, 0, 1)
    rows = np.arange(H)[:, None].repeat(W, 1)
    rw = (1 - a) * R[rows, x0] + a * R[rows, x0 + 1]
    return 255.0 * np.abs(L - rw)[inside].mean()


def karlsruhe(model):
    D = DATA + '/karlsruhe_0023'
    errs = []
    for i in range(30, 40):
        L, R = grey(f'{D}/I1_{i:06d}.png'), grey(f'{D}/I2_{i:06d}.png')
        d = read_pfm(f'{O}/sel_ka_{i:06d}/{MLG}/disparity.pfm')
        s = read_pfm(f'{O}/sel_ka_{i:06d}/sgbm/disparity.pfm')
        r = refine(model, L, R, d, s) if model else d
        errs.append(photometric_error(L, R, r))
    print(f'  Karlsruhe 30-39: photometric error {np.mean(errs):.2f}')


def bad(pred, gt, mask, t=2.0):
    valid = (gt > 0) & mask
    wrong = ~np.isfinite(pred) | (np.abs(np.nan_to_num(pred, nan=1e9) - gt) > t)
    return 100.0 * (wrong & valid).sum() / max(1, valid.sum())


def refine(model, L, R, d, s):
    with torch.no_grad():
        f = features(L, R, d, s)[None]
        out = d + model(f)[0, 0].numpy()
    out[~np.isfinite(d)] = np.nan
    return out


def score(model, sets):
    for name, items in sets.items():
        rows = []
        for frame, L, R, d, gt, s in items:
            r = refine(model, L, R, d, s) if model else d
            ans = np.isfinite(s)
            rows.append([bad(r, gt, np.ones_like(ans)), bad(r, gt, ans), bad(r, gt, ans, 1.0), bad(r, gt, ans, 0.5)])
        m = np.mean(rows, axis=0)
        print(f'  {name}: bad-2 {m[0]:.2f} / where SGBM answers {m[1]:.2f} (bad-1 {m[2]:.2f}, bad-0.5 {m[3]:.2f})')
    sys.stdout.flush()


def photometric_loss(model, real, crop, batch):
    """Mean 3x3 SAD of L against R warped by the refined disparity, on crops of unlabelled real frames."""
    total = 0
    for _ in range(batch):
        f, d, L, R = real[np.random.randint(len(real))]
        H, W = L.shape
        y, x = np.random.randint(H - crop + 1), np.random.randint(W - crop + 1)
        pred = d[y:y + crop, x:x + crop] + model(f[None, :, y:y + crop, x:x + crop])[0, 0]
        xs = torch.arange(x, x + crop, dtype=torch.float32)[None, :] - pred
        ys = torch.arange(y, y + crop, dtype=torch.float32)[:, None].expand(crop, crop)
        grid = torch.stack([2 * xs / (W - 1) - 1, 2 * ys / (H - 1) - 1], dim=-1)[None]
        rw = F.grid_sample(R[None, None], grid, mode='bilinear', padding_mode='border', align_corners=True)
        inside = ((xs >= 0) & (xs <= W - 1)).float()[None, None]
        err = F.avg_pool2d((L[None, None, y:y + crop, x:x + crop] - rw).abs(), 3, 1, 1)
        total = total + (err * inside).sum() / inside.sum().clamp(min=1)
    return total / batch


def train(steps, crop=128, batch=8):
    items = load_seq('train640', ROOT + '/train640') + load_seq('train_full', ROOT + '/train_full')
    data = [(features(L, R, d, s), torch.from_numpy(np.nan_to_num(d, nan=0.0)), torch.from_numpy(gt))
            for _, L, R, d, gt, s in items]
    real = []
    if SELF > 0:
        K = DATA + '/karlsruhe_0023'
        for i in range(30):
            L, R = grey(f'{K}/I1_{i:06d}.png'), grey(f'{K}/I2_{i:06d}.png')
            d = read_pfm(f'{O}/train_ka_{i:06d}/{MLG}/disparity.pfm')
            real.append((features(L, R, d, None), torch.from_numpy(np.nan_to_num(d, nan=0.0)),
                         torch.from_numpy(L), torch.from_numpy(R)))
    model = Refiner()
    opt = torch.optim.AdamW(model.parameters(), 1e-3, weight_decay=1e-5)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, 1e-3, total_steps=steps, pct_start=0.1)
    t0 = time.time()
    for step in range(steps):
        xs, ds, gs = [], [], []
        for _ in range(batch):
            f, d, g = data[np.random.randint(len(data))]
            H, W = g.shape
            y, x = np.random.randint(H - crop + 1), np.random.randint(W - crop + 1)
            xs.append(f[:, y:y + crop, x:x + crop]); ds.append(d[y:y + crop, x:x + crop]); gs.append(g[y:y + crop, x:x + crop])
        x, d, g = torch.stack(xs), torch.stack(ds), torch.stack(gs)
        pred = d + model(x)[:, 0]
        valid = (g > 0).float()
        loss = ((pred - g).abs().clamp(max=6) * valid).sum() / valid.sum().clamp(min=1)
        if real:
            loss = loss + SELF * photometric_loss(model, real, crop, 2)
        opt.zero_grad(); loss.backward(); opt.step(); sched.step()
        if step % 100 == 0 or step == steps - 1:
            base = ((d - g).abs().clamp(max=6) * valid).sum() / valid.sum().clamp(min=1)
            print(f'step {step} loss {loss.item():.3f} (input {base.item():.3f}) {time.time() - t0:.0f} s'); sys.stdout.flush()
    return model


if __name__ == '__main__':
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 1500
    if len(sys.argv) > 3:  # evaluate a saved refiner
        model = Refiner(); model.load_state_dict(torch.load(sys.argv[3])); model.eval()
        karlsruhe(None); karlsruhe(model); sys.exit(0)
    sets = selection()
    print('default (no learned refinement):'); score(None, sets)
    model = train(steps)
    torch.save(model.state_dict(), ROOT + '/refiner%s_%d_u%d_self%g.pt' % ('_sgbm' if SGBM_IN else '', CH, UNSHUFFLE, SELF))
    print('with the learned refinement:'); score(model, sets)
    if os.path.exists(f'{O}/sel_ka_000039/sgbm/disparity.pfm'):
        karlsruhe(None); karlsruhe(model)
