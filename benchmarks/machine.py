"""What the benchmarks were measured on: cores, CPU model and the load at the time.
Imports nothing of blockdem, so paired.py's coordinator can read it without loading a
tree of its own."""


def machine():
    """What the figures were measured on: cores, CPU model, load at the time."""
    import os
    import platform

    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as f:
            names = [line.split(":", 1)[1].strip() for line in f if line.startswith("model name")]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    return {"nproc": os.cpu_count(), "cpu": cpu, "python": platform.python_version(),
            "load": load()}


def load():
    """1-minute load average (other work on the machine slows every figure)."""
    try:
        with open("/proc/loadavg") as f:
            return float(f.read().split()[0])
    except OSError:
        return None
