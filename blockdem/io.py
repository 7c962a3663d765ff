"""Output of a model for ParaView: one VTU file a snapshot, and a .pvd time series;
checkpoints (save_model, load_model) to stop a run and go on with it bit for bit.

Sits on top of `model`: reads a Model's public results (and its block arrays in bulk),
never changes it.  The outline and contact-segment builders here are shared with
`plot`, so a figure and a VTU file show the same geometry.

What a VTU file holds (cell `kind` 0 = block, 1 = contact):

- one polygon cell per live block (discs as DISC_SIDES-gons), grouped by vertex count
  because meshio keeps one cell block per polygon size;
- one line cell per contact: a segment through the contact point along the contact
  normal, reaching towards both blocks' centroids (see `contact_segments`);
- cell data on every cell (zeros or -1 where an array does not apply to the kind):
  kind, block_id, fixed, displacement, velocity (m, m/s, 3 components, z = 0), spin
  (rad/s), angle (rad), stress (Pa, 3 x 3 tensor as 9 components, tension positive),
  mean_stress (Pa), contact_id, block_a, block_b, fn (N, compression +), fs (N),
  force (N, 3 components: force on block a), gap (m), state (ContactState bits).
"""

import json
import os
import tempfile
import warnings
import xml.etree.ElementTree as ET
from dataclasses import fields as dc_fields
from pathlib import Path

import numpy as np

from .errors import BlockdemError
from .integrate import Sleep
from .materials import Coulomb
from .model import History, Model
from .state import BlockFlag, Blocks, Contacts

# Sides of the polygon that stands for a disc in output files and figures.
DISC_SIDES = 24


def block_outlines(model, disc_sides=DISC_SIDES):
    """World outlines of the live blocks, in CSR form, built in bulk (no per-block loop).

    Returns (ids, start, points): ids int64[n] live block ids in increasing order;
    start int64[n + 1], outline of ids[k] is points[start[k]:start[k + 1]];
    points float64[m, 2] (m), counter-clockwise.  A disc becomes a regular
    `disc_sides`-gon inscribed in its circle.
    """
    b = model._blocks
    flags = b.flags[:b.n]
    ids = np.flatnonzero((flags & int(BlockFlag.REMOVED)) == 0)
    disc = (flags[ids] & int(BlockFlag.DISC)) != 0
    counts = np.where(disc, disc_sides, np.diff(b.vert_start)[ids]).astype(np.int64)
    start = np.zeros(len(ids) + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    owner = np.repeat(np.arange(len(ids)), counts)          # outline row -> k
    local = np.arange(start[-1]) - start[owner]             # vertex number in its outline
    points = np.empty((start[-1], 2))
    on_disc = disc[owner]
    poly = ~on_disc
    points[poly] = b.vert_world[b.vert_start[ids[owner[poly]]] + local[poly]]
    theta = 2.0 * np.pi * local[on_disc] / disc_sides
    blk = ids[owner[on_disc]]
    points[on_disc] = b.pos[blk] + b.radius[blk, None] * np.column_stack([np.cos(theta),
                                                                          np.sin(theta)])
    return ids, start, points


def contact_segments(model, contacts=None):
    """float64[c, 2, 2] (m): one segment a contact, for force plots and VTU lines.

    The segment runs through the contact point along the normal, from the contact
    towards block b's centroid and towards block a's, each part as long as the
    centroid's distance along the normal but at most half the smaller block's size
    (sqrt of its area), and at least 5 % of it.  Disc chains so run nearly centre to
    centre; an edge-to-edge joint (two sub-contacts) shows two parallel strokes at the
    ends of the shared edge, as UDEC's force plot does.
    """
    c = model.contacts if contacts is None else contacts
    b = model._blocks
    if not len(c):
        return np.zeros((0, 2, 2))
    size = np.minimum(np.sqrt(b.area[c.a]), np.sqrt(b.area[c.b]))
    into_a = np.einsum("ij,ij->i", b.pos[c.a] - c.point, c.normal)
    into_b = np.einsum("ij,ij->i", c.point - b.pos[c.b], c.normal)
    reach_a = np.clip(into_a, 0.05 * size, 0.5 * size)
    reach_b = np.clip(into_b, 0.05 * size, 0.5 * size)
    return np.stack([c.point - reach_b[:, None] * c.normal,
                     c.point + reach_a[:, None] * c.normal], axis=1)


def write_vtu(model, path, disc_sides=DISC_SIDES):
    """Write the live blocks and the contacts of `model` to a VTU file ParaView opens.

    The file is written to a temporary name first and then moved into place, so a
    reader never sees half a file; parent folders are created.  See the module
    docstring for the cells and arrays.  Returns the Path written.
    """
    import meshio  # only output needs it; keeps `import blockdem.plot` light

    path = Path(path)
    if path.suffix.lower() != ".vtu":
        raise BlockdemError(f"write_vtu: {str(path)!r} must end in .vtu")
    ids, start, outline = block_outlines(model, disc_sides)
    contacts = model.contacts
    segments = contact_segments(model, contacts)
    n_pts = len(outline)
    points = np.zeros((n_pts + 2 * len(segments), 3))
    points[:n_pts, :2] = outline
    points[n_pts:, :2] = segments.reshape(-1, 2)

    counts = np.diff(start)
    groups = [np.flatnonzero(counts == k) for k in np.unique(counts)]
    cells = [("polygon", start[g, None] + np.arange(counts[g[0]])) for g in groups]
    block_rows = [ids[g] for g in groups]
    if len(segments):
        cells.append(("line", n_pts + np.arange(2 * len(segments)).reshape(-1, 2)))

    block = _block_arrays(model)
    contact = _contact_arrays(contacts)
    cell_data = {}
    for name in list(block) + list(contact):
        parts = []
        for rows in block_rows:
            parts.append(block[name][rows] if name in block
                         else _blank(contact[name], len(rows)))
        if len(segments):
            parts.append(contact[name] if name in contact else _blank(block[name], len(contacts)))
        cell_data[name] = parts
    mesh = meshio.Mesh(points, cells, cell_data=cell_data if cells else {})
    _atomic(path, lambda tmp: meshio.write(tmp, mesh, file_format="vtu"))
    return path


def _block_arrays(model):
    """Per-block-id cell arrays (indexed by block id)."""
    n = model.n_blocks
    stress = model.stress
    tensor = np.zeros((n, 9))
    tensor[:, 0], tensor[:, 4] = stress[:, 0], stress[:, 1]
    tensor[:, 1] = tensor[:, 3] = stress[:, 2]
    return {
        "kind": np.zeros(n, dtype=np.int64),
        "block_id": np.arange(n, dtype=np.int64),
        "fixed": model.fixed.astype(np.int64),
        "displacement": _xyz(model.displacement),
        "velocity": _xyz(model.velocity),
        "spin": np.array(model.spin, dtype=float),
        "angle": np.array(model.angle, dtype=float),
        "stress": tensor,
        "mean_stress": 0.5 * (stress[:, 0] + stress[:, 1]),
    }


def _contact_arrays(c):
    """Per-contact cell arrays (row = contact row of model.contacts)."""
    tangent = np.column_stack([-c.normal[:, 1], c.normal[:, 0]])
    return {
        "kind": np.ones(len(c), dtype=np.int64),
        "contact_id": np.arange(len(c), dtype=np.int64),
        "block_a": c.a.astype(np.int64),
        "block_b": c.b.astype(np.int64),
        "fn": c.fn.astype(float),
        "fs": c.fs.astype(float),
        "force": _xyz(c.fn[:, None] * c.normal + c.fs[:, None] * tangent),
        "gap": c.gap.astype(float),
        "state": c.state.astype(np.int64),
    }


def _blank(like, n):
    """n rows shaped like `like`: -1 for integer arrays (no such id), 0 for floats."""
    fill = -1 if np.issubdtype(like.dtype, np.integer) else 0.0
    return np.full((n,) + like.shape[1:], fill, dtype=like.dtype)


def _xyz(v):
    out = np.zeros((len(v), 3))
    out[:, :2] = v
    return out


def _atomic(path, write):
    """Call write(tmp_path) on a temporary file beside `path`, then move it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


class VTUSeries:
    """A time series of VTU files and the .pvd collection ParaView opens as one dataset.

        series = bd.io.VTUSeries("out", name="tunnel")
        for stage in stages:
            ...; series.write(model)       # out/tunnel_0000.vtu, ..., out/tunnel.pvd

    Each write adds `name_NNNN.vtu` and rewrites `name.pvd` (atomically) to list every
    file so far.  append=True continues a series already in the folder (its .pvd is
    read back) instead of starting a new one over it.
    """

    def __init__(self, folder, name="step", append=False):
        if not name or any(ch in name for ch in "/\\"):
            raise BlockdemError(f"VTUSeries: name {name!r} must be a plain file stem")
        self.folder = Path(folder)
        self.name = name
        self.datasets = []          # (time in s, file name relative to the folder)
        if append and self.pvd.exists():
            self.datasets = _read_pvd(self.pvd)

    @property
    def pvd(self):
        """Path of the .pvd collection file."""
        return self.folder / f"{self.name}.pvd"

    def write(self, model, time=None):
        """Write the next file of the series at `time` (s, default model.time) and
        update the .pvd; returns the VTU path.  ParaView shows one dataset per time
        value, so a time that does not advance past the last one is warned about."""
        t = float(model.time if time is None else time)
        if self.datasets and t <= self.datasets[-1][0]:
            warnings.warn(f"VTUSeries {self.name!r}: time {t:.6g} s does not advance past the "
                          f"last dataset's ({self.datasets[-1][0]:.6g} s); ParaView will show "
                          f"only one of them (pass time= to write)", RuntimeWarning, stacklevel=2)
        file = f"{self.name}_{len(self.datasets):04d}.vtu"
        path = write_vtu(model, self.folder / file)
        self.datasets.append((t, file))
        _atomic(self.pvd, lambda tmp: _write_pvd(tmp, self.datasets))
        return path

    def __len__(self):
        return len(self.datasets)


def write_series(model, folder, name="step", time=None):
    """Add a snapshot of `model` to the series `name` in `folder` (continuing the .pvd
    already there, if any) and return the VTU path; see VTUSeries."""
    return VTUSeries(folder, name, append=True).write(model, time=time)


def _write_pvd(path, datasets):
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    collection = ET.SubElement(root, "Collection")
    for t, file in datasets:
        ET.SubElement(collection, "DataSet", timestep=repr(t), group="", part="0", file=file)
    ET.indent(root)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)


def _read_pvd(path):
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise BlockdemError(f"VTUSeries: cannot continue {str(path)!r}: {err}") from None
    return [(float(d.get("timestep", 0.0)), d.get("file"))
            for d in root.iter("DataSet")]


# ---------------------------------------------------------------------------- checkpoints
#
# A checkpoint is one .npz file (no pickle) holding every attribute of a Model, so that a
# loaded model continues bit for bit as the saved one would have.  Arrays go in as they
# are (dtype kept); scalars as 0-d arrays (a float's bits survive, json would also do but
# says nothing about int64 or inf); structure (which optional parts are None, joint laws,
# history names) in one JSON text stored as uint8 bytes under "meta".

# Version of the checkpoint layout; bump when a change means an older blockdem cannot
# read the new files.  load_model reads every version up to this one.
CHECKPOINT_FORMAT = 1

# How save_model treats each attribute of a Model (vars(model)); the tests fail when
# Model gains one that is not here, so a checkpoint can never silently drop state.
CHECKPOINT_SAVED = ("gravity", "rounding", "joints", "damping", "viscous", "time", "step",
                    "_blocks", "_contacts", "_pairs", "_candidates", "_groups",
                    "_relisted", "_broad_pos", "_broad_angle", "_broad_stale", "_skin", "_touch", "_user_dt", "_force_c",
                    "_load", "_ratio", "_histories", "_insitu", "_relax", "_ledger",
                    "sleep", "_applied", "_quiet", "_narrow_out")
# Not saved: `_good`, the rollback state of an unstable run; every entry point (cycle,
# run, solve) renews it before stepping, and a loaded model starts with its own state.
# _good is the rollback state (load makes a new one); progress is a display choice;
# _row_of is derived from the contacts' slots at the first step
CHECKPOINT_SKIPPED = ("_good", "progress", "threads", "_stage_times", "_clock", "_row_of",
                      "_table_key", "_table_cache", "_edges", "_sleep_cap", "_ratio_awake")

_MODEL_FLOATS = ("damping", "viscous", "time", "_skin", "_touch", "_ratio")
# Arrays saved as they are; one a Model of this version lacks is left out, and one a
# file lacks keeps the Model's default (a checkpoint from before it existed).
_MODEL_ARRAYS = ("gravity", "_pairs", "_candidates", "_groups", "_broad_pos", "_broad_angle",
                 "_force_c", "_load", "_ledger", "_quiet")
_MODEL_OPTIONAL = ("rounding", "_user_dt")     # float or None
# Floats added after format 1 first shipped: a file without one keeps the default.
_MODEL_LATER_FLOATS = ("_applied",)


class _LoadedHistory(History):
    """A History read back from a checkpoint: its rows, but no function (a function
    cannot be stored).  Recording with it raises until one is given again:

        model.histories["roof"].fn = lambda m: ...   # goes on recording, rows kept
    """

    def take(self, model):
        if self.fn is None:
            raise BlockdemError(
                f"history {self.name!r} was loaded from a checkpoint without its function "
                f"(functions cannot be saved), so it cannot record step {model.step}: set "
                f"model.histories[{self.name!r}].fn = <function of the model> to go on "
                f"recording (its rows are kept), or start it again with model.history()")
        super().take(model)


def save_model(model, path):
    """Save everything `model` needs to continue to a checkpoint (.npz) at `path`.

    Loading it (load_model, bd.Model.load) gives a model that goes on bit-identically
    to this one: block and contact arrays (shear histories included), joint laws,
    settings, time, step, broad-phase state, in situ field and excavation relaxation
    in progress.  Histories keep their rows (step, time, value; a value must be a
    number or an array of the same shape at every row) but not their functions.
    The file is written exactly at `path` (no ".npz" is added), to a temporary file
    beside it first and then moved into place, so a crash mid-write leaves any older
    checkpoint there whole.  Parent folders are created.  Returns the Path written.
    """
    from . import __version__  # the package sets it after importing io

    path = Path(path)
    unknown = sorted(set(vars(model)) - set(CHECKPOINT_SAVED) - set(CHECKPOINT_SKIPPED))
    if unknown:
        raise BlockdemError(f"save_model: this blockdem does not know how to save Model "
                            f"attributes {unknown}; please report it")
    arrays, meta = {}, {"joints": [], "histories": []}
    b, c = model._blocks, model._contacts
    arrays["blocks.n"] = np.int64(b.n)
    for name in b.names():
        arrays[f"blocks.{name}"] = getattr(b, name)
    arrays["contacts.n"] = np.int64(c.n)
    for name in c.names():
        arrays[f"contacts.{name}"] = getattr(c, name)
    for name in _MODEL_ARRAYS:
        if hasattr(model, name):
            arrays[name] = getattr(model, name)
    for name in _MODEL_FLOATS + _MODEL_LATER_FLOATS:
        arrays[name] = np.float64(getattr(model, name))
    rule = model._sleep_rule()
    meta["sleep"] = None if rule is None else {f.name: getattr(rule, f.name)
                                               for f in dc_fields(rule)}
    for name in _MODEL_OPTIONAL:
        value = getattr(model, name)
        meta[name] = value is not None
        if value is not None:
            arrays[name] = np.float64(value)
    arrays["step"] = np.int64(model.step)
    arrays["_broad_stale"] = np.bool_(model._broad_stale)
    arrays["_relisted"] = np.bool_(model._relisted)
    # last step's narrow phase: the next one tells from it which contacts changed
    arrays["_narrow_out.codes"], arrays["_narrow_out.floats"], _, _ = model._narrow_out
    for joint in model.joints:
        meta["joints"].append({f.name: getattr(joint, f.name) for f in dc_fields(joint)})
    meta["insitu"] = model._insitu is not None
    if model._insitu is not None:
        stress, grad, datum = model._insitu
        arrays["insitu.stress"], arrays["insitu.gradient"] = stress, grad
        arrays["insitu.datum"] = np.float64(datum)
    meta["relax"] = model._relax is not None
    if model._relax is not None:
        force, moment, total, left = model._relax
        arrays["relax.force"], arrays["relax.moment"] = force, moment
        arrays["relax.steps"] = np.array([total, left], dtype=np.int64)
    for k, (name, record) in enumerate(model._histories.items()):
        meta["histories"].append({"name": record.name, "key": name, "every": record.every,
                                  "scalar": _history_arrays(record, arrays, f"history{k}")})
    arrays["meta"] = np.frombuffer(json.dumps(meta, default=_plain).encode("utf-8"), dtype=np.uint8)
    arrays["format_version"] = np.int64(CHECKPOINT_FORMAT)
    arrays["blockdem_version"] = np.array(__version__)
    _atomic_file(path, lambda f: np.savez(f, **arrays))
    return path


def _plain(value):
    """A NumPy scalar in a joint law as the Python number json writes."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} cannot go into a checkpoint's metadata")


def _history_arrays(record, arrays, prefix):
    """Put a History's rows into `arrays`; returns whether its values are scalars."""
    rows = record._rows
    arrays[f"{prefix}.step"] = np.array([r[0] for r in rows], dtype=np.int64)
    arrays[f"{prefix}.time"] = np.array([r[1] for r in rows], dtype=np.float64)
    values = [np.asarray(r[2]) for r in rows]
    shapes = {v.shape for v in values}
    if len(shapes) > 1:
        raise BlockdemError(f"save_model: history {record.name!r} has values of several "
                            f"shapes {sorted(shapes)}; a checkpoint keeps one shape a history")
    bad = [v.dtype for v in values if v.dtype.kind not in "biuf"]
    if bad:
        raise BlockdemError(f"save_model: history {record.name!r} has values of type {bad[0]}; "
                            f"a checkpoint keeps numbers and arrays of numbers")
    arrays[f"{prefix}.value"] = np.stack(values) if values else np.zeros(0)
    return not values or shapes == {()}


def _atomic_file(path, write):
    """Call write(file) on a binary temporary file beside `path`, then move it into place;
    on any failure the temporary file goes and `path` is untouched."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def load_model(path):
    """Read a checkpoint written by save_model and return the Model, ready to go on.

    Histories come back with their rows and fn = None: set `model.histories[name].fn`
    again to go on recording (cycling before that raises BlockdemError naming the
    history).  A file that is missing, damaged or not a checkpoint, or one written in
    a newer format than this blockdem reads, raises BlockdemError naming the path.
    """
    path = Path(path)
    data, meta = _read_checkpoint(path)
    try:
        return _build_model(data, meta)
    except KeyError as err:
        raise BlockdemError(f"checkpoint {str(path)!r} lacks {err.args[0]!r}: the file is "
                            f"damaged or not a blockdem checkpoint") from None


def _read_checkpoint(path):
    """(arrays, meta) of the checkpoint at `path`, every array read into memory."""
    if not path.is_file():
        raise BlockdemError(f"no checkpoint at {str(path)!r}: the file does not exist")
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {name: f[name] for name in f.files}
    except Exception as err:  # zipfile, zlib, numpy format and pickle refusals alike
        raise BlockdemError(f"cannot read checkpoint {str(path)!r}: the file is damaged or "
                            f"not a blockdem checkpoint ({type(err).__name__}: {err})") from None
    if "format_version" not in data or "meta" not in data:
        raise BlockdemError(f"{str(path)!r} is not a blockdem checkpoint (no format_version)")
    version = int(data["format_version"])
    written_by = str(data.get("blockdem_version", "unknown"))
    if version > CHECKPOINT_FORMAT:
        from . import __version__

        raise BlockdemError(f"checkpoint {str(path)!r} has format version {version} (written "
                            f"by blockdem {written_by}); this blockdem {__version__} reads "
                            f"format versions up to {CHECKPOINT_FORMAT}: upgrade blockdem")
    try:
        meta = json.loads(data["meta"].tobytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as err:
        raise BlockdemError(f"checkpoint {str(path)!r}: damaged metadata ({err})") from None
    return data, meta


def _build_model(data, meta):
    joints = [Coulomb(**j) for j in meta["joints"]]
    model = Model(gravity=data["gravity"], joint=joints[0])
    model.joints = joints
    blocks = Blocks()
    for name in blocks.names():
        setattr(blocks, name, data[f"blocks.{name}"])
    blocks.n = int(data["blocks.n"])
    contacts = Contacts()
    for name in contacts.names():
        setattr(contacts, name, data[f"contacts.{name}"])
    contacts.n = int(data["contacts.n"])
    model._blocks, model._contacts = blocks, contacts
    for name in _MODEL_ARRAYS:
        if name in data:
            setattr(model, name, data[name])
    for name in _MODEL_FLOATS:
        setattr(model, name, float(data[name]))
    for name in _MODEL_LATER_FLOATS:
        if name in data:
            setattr(model, name, float(data[name]))
    if meta.get("sleep"):
        model.sleep = Sleep(**meta["sleep"])
    if len(model._quiet) != blocks.n:                   # a file from before sleeping
        model._quiet = np.zeros(blocks.n, dtype=np.int64)
    for name in _MODEL_OPTIONAL:
        setattr(model, name, float(data[name]) if meta[name] else None)
    model.step = int(data["step"])
    model._broad_stale = bool(data["_broad_stale"])
    if "_relisted" in data:
        model._relisted = bool(data["_relisted"])
    if "_narrow_out.codes" in data:
        codes = data["_narrow_out.codes"]
        model._narrow_out = (codes, data["_narrow_out.floats"],
                             np.zeros(len(codes) // 2, dtype=np.int64),
                             np.zeros(len(codes) // 2, dtype=np.uint8))
    if meta["insitu"]:
        model._insitu = (data["insitu.stress"], data["insitu.gradient"],
                         float(data["insitu.datum"]))
    if meta["relax"]:
        total, left = (int(s) for s in data["relax.steps"])
        model._relax = [data["relax.force"], data["relax.moment"], total, left]
    for k, h in enumerate(meta["histories"]):
        record = _LoadedHistory(h["name"], None, int(h["every"]))
        step, time_, value = (data[f"history{k}.{part}"] for part in ("step", "time", "value"))
        record._rows = [(int(s), float(t), v if h["scalar"] else v.copy())
                        for s, t, v in zip(step, time_, value)]
        model._histories[h["key"]] = record
    model._keep_good()
    return model


def checkpoint_info(path):
    """What a checkpoint holds, without building the model: a dict with format_version,
    blockdem_version, time (s), step, blocks, live, removed, fixed, discs, contacts,
    joints, histories (name -> number of rows)."""
    path = Path(path)
    data, meta = _read_checkpoint(path)
    try:
        flags = data["blocks.flags"]
        return {
            "path": str(path),
            "format_version": int(data["format_version"]),
            "blockdem_version": str(data.get("blockdem_version", "unknown")),
            "time": float(data["time"]),
            "step": int(data["step"]),
            "blocks": int(data["blocks.n"]),
            "live": int(np.sum((flags & int(BlockFlag.REMOVED)) == 0)),
            "removed": int(np.sum((flags & int(BlockFlag.REMOVED)) != 0)),
            "fixed": int(np.sum(((flags & int(BlockFlag.FIXED)) != 0)
                                & ((flags & int(BlockFlag.REMOVED)) == 0))),
            "discs": int(np.sum(((flags & int(BlockFlag.DISC)) != 0)
                                & ((flags & int(BlockFlag.REMOVED)) == 0))),
            "contacts": int(data["contacts.n"]),
            "joints": len(meta["joints"]),
            "histories": {h["key"]: len(data[f"history{k}.step"])
                          for k, h in enumerate(meta["histories"])},
        }
    except KeyError as err:
        raise BlockdemError(f"checkpoint {str(path)!r} lacks {err.args[0]!r}: the file is "
                            f"damaged or not a blockdem checkpoint") from None
