"""Offline labelling from the command line: export, label, import.

Run::

    python -m sdp_torchrl.human.offline export runs/human_study/p01/run_A queries_p01
    python -m sdp_torchrl.human.offline label queries_p01            # terminal
    python -m sdp_torchrl.human.offline label queries_p01 --browser  # the study's page
    python -m sdp_torchrl.human.offline import queries_p01 runs/human_study/p01/run_A

then re-run the run's command: it resumes with the imported labels. See
:mod:`sdp_torchrl.human._offline` for what each step checks.
"""

from __future__ import annotations

import argparse
import sys

from sdp_torchrl.human._clips import DEFAULT_FPS
from sdp_torchrl.human._journal import FolderInUseError
from sdp_torchrl.human._offline import (
    export_queries,
    import_labels,
    label_folder,
    label_in_browser,
)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m sdp_torchrl.human.offline",
                                     description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    export = sub.add_parser("export", help="render a run's unanswered queries to a folder")
    export.add_argument("run_dir")
    export.add_argument("folder")
    export.add_argument("--env-id", default=None, help="default: the run's config.yaml")
    export.add_argument("--clip-size", type=int, default=256)
    export.add_argument("--fps", type=float, default=float(DEFAULT_FPS))
    export.add_argument("--speed", type=float, default=1.0)
    label = sub.add_parser("label", help="answer the exported queries (labels.jsonl)")
    label.add_argument("folder")
    label.add_argument("--answers", default=None,
                       help="a file of answers, one a line (1, 2, e, s), instead of typing")
    label.add_argument("--open", action="store_true", help="open each clip in a viewer")
    label.add_argument("--browser", action="store_true",
                       help="serve the study's labelling page instead of the terminal")
    label.add_argument("--port", type=int, default=8765)
    imp = sub.add_parser("import", help="write labels.jsonl into the run's answer journal")
    imp.add_argument("folder")
    imp.add_argument("run_dir")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs one subcommand; returns the exit status (2 with a message on bad input).

    Args:
        argv: the arguments (``sys.argv[1:]`` if None).
    """
    args = _parser().parse_args(argv)
    try:
        if args.command == "export":
            manifest = export_queries(args.run_dir, args.folder, env_id=args.env_id,
                                      clip_size=args.clip_size, fps=args.fps, speed=args.speed)
            print(f"exported {len(manifest['queries'])} queries to {args.folder}")
        elif args.command == "label" and args.browser:
            label_in_browser(args.folder, port=args.port)
        elif args.command == "label":
            if args.answers is None:
                label_folder(args.folder, open_clips=args.open)
            else:
                with open(args.answers, encoding="utf-8") as answers:
                    label_folder(args.folder, stdin=answers, open_clips=args.open)
        else:
            count = import_labels(args.folder, args.run_dir)
            print(f"imported {count} labels into {args.run_dir}; re-run its command to "
                  "resume training with them")
    except (OSError, ValueError, FolderInUseError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
