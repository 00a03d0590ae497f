#!/usr/bin/env python3
"""Writes a model file made of one file's network and another's learned full-resolution refinement.

How models/mlg_stereo_live.safetensors was made (docs/training.md, "The live model"): the distilled network
from its training run, the refinement of models/mlg_stereo_default.safetensors, the configuration renamed.
Python's standard library only (safetensors is a JSON header and raw tensor bytes).

usage: add_learned_refinement.py [--replace] NETWORK_FILE REFINEMENT_FILE OUT_FILE [CONFIGURATION_NAME]

--replace: NETWORK_FILE's own refinement, if it has one, is left out (a shipped model with another refinement).
"""
import json
import struct
import sys

PREFIX = 'full_resolution_refinement.'
META_KEYS = ('full_resolution_refinement', 'refinement_trainer_options')


def read(path):
    with open(path, 'rb') as f:
        data = f.read()
    if len(data) < 8:
        sys.exit('%s: not a safetensors file' % path)
    n = struct.unpack('<Q', data[:8])[0]
    try:
        header = json.loads(data[8:8 + n])
    except ValueError as e:
        sys.exit('%s: unreadable safetensors header: %s' % (path, e))
    return header, data[8 + n:]


def main(argv):
    replace = '--replace' in argv[1:]
    argv = [a for a in argv if a != '--replace']
    if len(argv) not in (4, 5):
        sys.exit(__doc__)
    network, refinement, out = argv[1:4]
    hn, dn = read(network)
    if replace:
        hn = {k: v for k, v in hn.items() if not k.startswith(PREFIX)}
    hr, dr = read(refinement)
    meta = dict(hn.pop('__metadata__', {}))
    if replace:
        meta = {k: v for k, v in meta.items() if k not in META_KEYS}
    rmeta = hr.pop('__metadata__', {})
    if 'config' not in meta:
        sys.exit('%s: no model configuration in its metadata' % network)
    if META_KEYS[0] not in rmeta or not any(k.startswith(PREFIX) for k in hr):
        sys.exit('%s: has no learned refinement' % refinement)
    if any(k.startswith(PREFIX) for k in hn):
        sys.exit('%s: already has a learned refinement (--replace leaves it out)' % network)
    if len(argv) == 5:
        config = json.loads(meta['config'])
        config['name'] = argv[4]
        meta['config'] = json.dumps(config, indent=2, sort_keys=True)
    for k in META_KEYS:
        if k in rmeta:
            meta[k] = rmeta[k]
    header, chunks, offset = {}, [], 0
    for tensors, data, keep in ((hn, dn, lambda k: True), (hr, dr, lambda k: k.startswith(PREFIX))):
        for k, v in tensors.items():
            if not keep(k):
                continue
            start, end = v['data_offsets']
            chunks.append(data[start:end])
            header[k] = {'dtype': v['dtype'], 'shape': v['shape'], 'data_offsets': [offset, offset + end - start]}
            offset += end - start
    header['__metadata__'] = meta
    text = json.dumps(header, separators=(',', ':')).encode()
    text += b' ' * ((8 - len(text) % 8) % 8)
    with open(out, 'wb') as f:
        f.write(struct.pack('<Q', len(text)))
        f.write(text)
        for c in chunks:
            f.write(c)


if __name__ == '__main__':
    main(sys.argv)
