"""`socs generate`: a workspace nobody tuned for, written as a scenario file."""

from __future__ import annotations

from socs_mj.cli.errors import InputError
from socs_mj.config import parse_override


def cmd_generate(args) -> int:
    """Every argument is checked before the workspace is drawn; --list needs no family."""
    from socs_mj.analysis.workspaces import FAMILIES, generate

    if args.list:
        for name, family in FAMILIES.items():
            print(f"{name:<10} {family.summary}; {family.ranges()}")
        return 0
    names = ", ".join(FAMILIES)
    if args.family is None:
        raise InputError(f"socs generate: FAMILY: missing (one of {names}; or --list)")
    if args.family not in FAMILIES:
        raise InputError(f"socs generate: FAMILY: unknown family {args.family!r} (one of {names})")
    if args.seed < 0:
        raise InputError("socs generate: --seed: must be >= 0")
    if args.out is not None and args.out.is_dir():
        raise InputError(f"socs generate: --out: {args.out} is a directory")
    overrides = dict(parse_override(text) for text in args.overrides)
    text = generate(args.family, args.seed, overrides)
    if args.out is None:
        print(text, end="")
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    print(f"written  {args.out}")
    return 0
