"""The ``tpadsl`` command line.

Exit codes: 0 success; 1 bad input (a .tpa, IR or scene error, reported as
``file:line:col: error: ...``) or some scenes failed; 2 bad usage; 3 an internal error (a bug:
run with ``--traceback`` and report it).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from . import __version__
from .errors import SceneFormatError, TpaError

EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_INTERNAL = 0, 1, 2, 3


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tpadsl", description="Text-to-physics-animation dataset generator.")
    p.add_argument("--version", action="version", version=f"tpadsl {__version__}")
    p.add_argument("--traceback", action="store_true", help="show internal tracebacks")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    c = sub.add_parser("compile", help="compile a .tpa grammar to JSON IR")
    c.add_argument("file", help=".tpa file")
    c.add_argument("-o", "--output", help="IR file to write (default: stdout)")
    c.add_argument("-I", "--include", action="append", default=[], metavar="DIR", help="import search directory")

    k = sub.add_parser("check", help="check a .tpa grammar and report every error")
    k.add_argument("file")
    k.add_argument("-I", "--include", action="append", default=[], metavar="DIR")

    s = sub.add_parser("sample", help="sample scenes from a grammar (.tpa) or IR (.json)")
    s.add_argument("grammar", nargs="?", help=".tpa or IR .json file (default: the TPA-Net grammar)")
    s.add_argument("-n", "--count", type=int, default=1, help="number of scenes (default 1)")
    s.add_argument("--seed", type=int, default=0, help="dataset seed (default 0)")
    s.add_argument("--start", type=int, default=0, help="index of the first scene (default 0)")
    s.add_argument("-o", "--output", help="directory for scene files (default: print to stdout)")
    s.add_argument("--workers", type=int, default=1, help="processes to use (default 1)")
    s.add_argument("--max-attempts", type=int, default=None, help="attempt budget per scene (default 200)")
    s.add_argument("--replay", metavar="SCENE", help="re-sample one scene file and write it again")
    s.add_argument("--check", action="store_true", help="with --replay: compare with the file, exit 1 if different")
    s.add_argument("--ir", help="with --replay: grammar or IR to use instead of the one the scene names")
    s.add_argument("-I", "--include", action="append", default=[], metavar="DIR")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    b = sub.add_parser("backends", help="list installed simulator and renderer backends")
    b.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    return p


def main(argv=None) -> int:
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits on bad usage and on --help / --version
        return EXIT_USAGE if exc.code not in (0, None) else EXIT_OK
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        return _COMMANDS[args.command](args)
    except TpaError as e:
        print(e.render(getattr(e, "_sources", None)), file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - the last line of defence for the user
        if args.traceback:
            raise
        print(f"tpadsl: internal error: {type(e).__name__}: {e} (run with --traceback and report it)",
              file=sys.stderr)
        return EXIT_INTERNAL


def default_grammar() -> str:
    from importlib import resources
    return str(resources.files("tpadsl.grammar").joinpath("tpa_net.tpa"))


def load_program(path: str, include=()):
    """A Program from a .tpa file or an IR .json file."""
    from .compile import Program, compile_file
    p = Path(path)
    if p.suffix == ".json":
        try:
            ir = json.loads(p.read_text(encoding="utf-8"))
        except OSError as exc:
            raise SceneFormatError(f"cannot read {p}: {exc.strerror}")
        except json.JSONDecodeError as exc:
            raise SceneFormatError(f"{p}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}")
        return Program.from_ir(ir)
    return compile_file(p, search_path=list(include))


def _cmd_compile(args) -> int:
    prog = load_program(args.file, args.include)
    text = prog.to_json()
    if args.output:
        from .scene import write_atomic
        Path(args.output).parent.mkdir(parents=True, exist_ok=True)
        write_atomic(Path(args.output), text)
        print(f"{args.output}: {prog.hash}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _cmd_check(args) -> int:
    prog = load_program(args.file, args.include)
    ir = prog.ir
    print(f"{args.file}: ok: {len(ir['symbols'])} symbols, {len(ir['nodes'])} nodes, "
          f"{sum(len(n['features']) for n in ir['nodes'].values())} features, {len(ir['dynamics'])} dynamic models "
          f"({', '.join(ir['dynamics'])}); {prog.hash}")
    return EXIT_OK


def _cmd_backends(args) -> int:
    from .backends import backends_main
    return backends_main(args.rest)


def _cmd_sample(args) -> int:
    from . import batch
    if args.count < 0 or args.workers < 1 or args.start < 0 or args.seed < 0:
        print("tpadsl sample: --count, --start and --seed must be >= 0 and --workers >= 1", file=sys.stderr)
        return EXIT_USAGE
    if args.replay:
        return batch.replay(args.replay, ir_path=args.ir, output=args.output, check=args.check,
                            include=args.include)
    source = args.grammar or default_grammar()
    prog = load_program(source, args.include)
    t0 = time.perf_counter()
    report = batch.sample_many(prog, source=source, seed=args.seed, start=args.start, count=args.count,
                               output=args.output, workers=args.workers, max_attempts=args.max_attempts,
                               progress=not args.quiet and args.output is not None)
    dt = time.perf_counter() - t0
    if args.output and not args.quiet:
        print(f"{report['written']} scenes written to {args.output} in {dt:.2f} s "
              f"({report['written'] / dt if dt else 0:.0f} scenes/s); {len(report['failed'])} failed",
              file=sys.stderr)
    for f in report["failed"][:20]:
        print(f["error"], file=sys.stderr)
    return EXIT_INPUT if report["failed"] else EXIT_OK


_COMMANDS = {"compile": _cmd_compile, "check": _cmd_check, "sample": _cmd_sample, "backends": _cmd_backends}

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
