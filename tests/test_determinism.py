"""Determinism: the same script gives bit-identical results run after run, in separate
processes (a hash of positions, velocities and contact forces after N steps)."""

import subprocess
import sys

SCRIPT = """
import hashlib, numpy as np, blockdem as bd
model = bd.Model(joint=bd.Coulomb(friction=35.0, cohesion=1e4, tension=1e4))
model.add_block([(-1, -1), (9, -1), (9, 0), (-1, 0)], fixed=True)
model.add_blocks(bd.cut(bd.box(0, 0, 8, 3), [bd.JointSet(dip=0, spacing=0.5),
                                             bd.JointSet(dip=90, spacing=1.0, trace=2.0, gap=0.5)]))
model.add_disc((4.0, 3.6), 0.5)
model.cycle(300)
h = hashlib.sha256()
for a in (model.position, model.angle, model.velocity, model.contacts.fn, model.contacts.fs):
    h.update(np.ascontiguousarray(a).tobytes())
print(h.hexdigest(), model.n_blocks, len(model.contacts))
"""


def test_same_script_same_state_hash_in_separate_processes():
    runs = [subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                           check=True).stdout.split() for _ in range(2)]
    print(runs[0])
    assert runs[0] == runs[1]
    assert int(runs[0][2]) > 20          # the scene really has contacts
