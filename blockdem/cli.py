"""The `blockdem` command: run a user script, run a shipped example, inspect a checkpoint.

    blockdem run script.py [args...]        run a script as `python script.py args...`
    blockdem example tunnel [--small] [--out DIR] [example args...]
    blockdem info run.npz                   what a checkpoint holds

Sits on top of everything else; `main(argv)` returns the exit code, so tests call it
directly.  The examples install with the package as `blockdem.examples` (the repository's
`examples` folder, mapped in pyproject.toml); the folder named by the BLOCKDEM_EXAMPLES
environment variable comes first, and a source checkout's `examples` folder (beside the
package folder) stands in where the package data is missing, as on a path-only checkout
or an editable install made before the mapping.
"""

import argparse
import importlib.resources
import importlib.util
import os
import runpy
import sys
import traceback
from pathlib import Path

from . import __version__
from .errors import BlockdemError

# What `--small` passes to an example's main(): its quick mode, the one the tests run.
# An example module may define SMALL_ARGV to say otherwise.
SMALL_ARGV = ("--size", "tiny")


def examples_folder():
    """Path of the examples folder: $BLOCKDEM_EXAMPLES, else the installed package data
    (package_examples), else `examples` beside the package folder (checkout_examples);
    None when there is none."""
    env = os.environ.get("BLOCKDEM_EXAMPLES")
    if env:
        return Path(env) if Path(env).is_dir() else None
    for folder in (package_examples(), checkout_examples()):
        if folder is not None and folder.is_dir():
            return folder
    return None


def package_examples():
    """Folder of the package `blockdem.examples` as installed, or None without it."""
    try:
        folder = importlib.resources.files("blockdem.examples")
    except ModuleNotFoundError:
        return None
    # The examples are run from files (runpy, spec_from_file_location): only an
    # installation on the file system, not a zip, serves them.
    return folder if isinstance(folder, Path) else None


def checkout_examples():
    """The `examples` folder of a source checkout: beside the package folder."""
    return Path(__file__).resolve().parent.parent / "examples"


def available_examples(folder=None):
    """dict name -> script Path of the examples: folders NAME holding NAME.py."""
    folder = examples_folder() if folder is None else folder
    if folder is None:
        return {}
    return {p.name: p / f"{p.name}.py" for p in sorted(folder.iterdir())
            if p.is_dir() and (p / f"{p.name}.py").is_file()}


def main(argv=None):
    """Entry point of the `blockdem` command; returns the exit code."""
    parser = _parser()
    args, extra = parser.parse_known_args(sys.argv[1:] if argv is None else list(argv))
    if args.command is None:
        parser.print_help()
        return 2
    if extra and args.command != "example":
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        if args.command == "run":
            return _run(args.script, args.args)
        if args.command == "example":
            return _example(args.name, args.small, args.out, extra)
        return _info(args.file)
    except BlockdemError as err:
        print(f"blockdem {args.command}: error: {err}", file=sys.stderr)
        return 1


def _parser():
    parser = argparse.ArgumentParser(
        prog="blockdem", description="blockdem: two-dimensional distinct element code for "
                                     "jointed rock.")
    parser.add_argument("--version", action="version", version=f"blockdem {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", help="run a Python script (as `python script.py args`)",
                         description="Run a user script as __main__, with sys.argv = "
                                     "[script, args...], as `python script.py args...` would; "
                                     "the exit code is the script's.")
    run.add_argument("script", help="path of the Python script")
    run.add_argument("args", nargs=argparse.REMAINDER, help="arguments passed to the script")

    examples = available_examples()
    listing = (f"available examples: {', '.join(examples)}" if examples else
               "no examples folder found")
    example = sub.add_parser(
        "example", help="run one of the examples shipped with the package",
        description="Run examples/NAME/NAME.py through its main(). Arguments after NAME "
                    "that are not listed here go to the example (e.g. --scenario clamped).",
        epilog=listing)
    example.add_argument("name", metavar="NAME", help=listing)
    example.add_argument("--small", action="store_true",
                         help="the example's quick mode (" + " ".join(SMALL_ARGV) + ")")
    example.add_argument("--out", metavar="DIR", help="output folder (default: the example's)")

    info = sub.add_parser("info", help="show what a checkpoint (.npz) holds",
                          description="Print the format version, time, step, blocks "
                                      "(live, removed, fixed), contacts, joints and "
                                      "histories of a checkpoint written by Model.save.")
    info.add_argument("file", help="checkpoint file (.npz)")
    return parser


def _run(script, args):
    path = Path(script)
    if not path.is_file():
        raise BlockdemError(f"no script {script!r}")
    saved_argv, saved_path = sys.argv[:], sys.path[:]
    sys.argv = [str(path), *args]
    sys.path.insert(0, str(path.resolve().parent))    # as `python script.py` does
    try:
        runpy.run_path(str(path), run_name="__main__")
    except SystemExit as exit_:
        return _exit_code(exit_)
    except Exception:
        traceback.print_exc()
        return 1
    finally:
        sys.argv, sys.path[:] = saved_argv, saved_path
    return 0


def _example(name, small, out, extra):
    folder = examples_folder()
    if folder is None:
        env = os.environ.get("BLOCKDEM_EXAMPLES")
        looked = (f"BLOCKDEM_EXAMPLES={env} is not a folder" if env else
                  f"no package blockdem.examples installed and no {checkout_examples()}")
        raise BlockdemError(f"no examples folder: {looked}; reinstall blockdem, or set "
                            f"BLOCKDEM_EXAMPLES to the folder that holds them")
    examples = available_examples(folder)
    if name not in examples:
        raise BlockdemError(f"no example {name!r} in {folder}; available: "
                            f"{', '.join(examples) or 'none'}")
    script = examples[name]
    saved_argv, saved_path = sys.argv[:], sys.path[:]
    sys.argv = [str(script)]                          # its --help names the example
    sys.path.insert(0, str(script.parent))            # the example's own helpers
    try:
        spec = importlib.util.spec_from_file_location(f"blockdem_example_{name}", script)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module               # dataclasses and pickle look it up
        spec.loader.exec_module(module)
        if not callable(getattr(module, "main", None)):
            raise BlockdemError(f"example {name!r} ({script}) has no main(argv)")
        argv = list(getattr(module, "SMALL_ARGV", SMALL_ARGV)) if small else []
        argv += ["--out", out] if out is not None else []
        module.main(argv + list(extra))
    except SystemExit as exit_:
        return _exit_code(exit_)
    finally:
        sys.argv, sys.path[:] = saved_argv, saved_path
    return 0


def _info(file):
    from .checkpoint import info as checkpoint_info

    info = checkpoint_info(file)
    histories = info["histories"]
    lines = [
        f"checkpoint      {info['path']}",
        f"format version  {info['format_version']} (written by blockdem "
        f"{info['blockdem_version']})",
        f"time            {info['time']:.6g} s",
        f"step            {info['step']}",
        f"blocks          {info['blocks']} ({info['live']} live, {info['removed']} removed, "
        f"{info['fixed']} fixed, {info['discs']} discs)",
        f"contacts        {info['contacts']}",
        f"joints          {info['joints']}",
        f"histories       {len(histories)}"
        + "".join(f"\n  {name}: {rows} rows" for name, rows in histories.items()),
    ]
    print("\n".join(lines))
    return 0


def _exit_code(exit_):
    """The exit status a SystemExit stands for, as the interpreter computes it."""
    code = exit_.code
    if code is None:
        return 0
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
