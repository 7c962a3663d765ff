"""Writing output files atomically: to a temporary file beside the target, then moved
into place with the mode the umask gives, so a reader never sees half a file and a
crash leaves any older file whole.  Used by checkpoint, io and plot.
"""

import os
import tempfile


def atomic_write(path, write, suffix=None, sync=False):
    """Call write(tmp_path) on a temporary file beside `path` (a pathlib.Path; parent
    folders are created), then move it into place with the mode the umask gives.
    suffix: the temporary file's (writers that choose a format by it need the target's);
    sync: flush it to disk first (checkpoints).  On any failure the temporary file goes
    and `path` is untouched."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or ".tmp",
                               dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        if sync:
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
        umask_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def umask_mode(tmp):
    """Give `tmp`, a file of tempfile.mkstemp (mode 0600, private), the mode open() would
    have given it: 0666 less the process's umask, so the moved file is as readable as
    any other the user writes."""
    mask = os.umask(0o022)      # reading the umask means setting it: put it straight back
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)
