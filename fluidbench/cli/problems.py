"""`fluidbench list` and `fluidbench problems generate|label`: the presets and problems, seeded families, labels."""

from __future__ import annotations

import argparse
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from fluidbench.bench.progress import progress_bar
from fluidbench.planning.registry import PROJECT_ROOT, available_presets, load_preset
from fluidbench.studies.families import FAMILIES
from fluidbench.studies.labels import Reference, label_file, needs_labels
from fluidbench.world.difficulty import TIERS
from fluidbench.world.errors import InputError
from fluidbench.world.problem import Problem, load_problems


def cmd_list(args: argparse.Namespace) -> int:
    """fluidbench list: presets, and problems grouped by family (--problems: one line per problem)."""
    print("presets (planners/*.toml):")
    for name, path in available_presets().items():
        preset = load_preset(path)
        kind = "anytime" if preset.anytime else "first solution"
        print(f"  {name:16s} {preset.algorithm:32s} {kind:15s} checker={preset.checker:6s} role={preset.role}")
    root = Path("problems") if Path("problems").is_dir() else PROJECT_ROOT / "problems"
    problems = load_problems([root])
    if args.problems:
        print("problems:")
        for problem in problems:
            print(f"  {problem.name:20s} family={problem.family:10s} queries={len(problem.queries):<4d} "
                  f"obstacles={len(problem.obstacles)}  {problem.source}")
        return 0
    print(f"problems ({root}/, by family; `fluidbench list --problems` lists each):")
    for family, members in group_by_family(problems).items():
        queries = sum(len(p.queries) for p in members)
        folders = sorted({str(Path(p.source).parent) for p in members if p.source})
        shown = ", ".join(p.name for p in members[:3]) + (", ..." if len(members) > 3 else "")
        print(f"  {family or '(none)':10s} {len(members):4d} problems {queries:5d} queries  {', '.join(folders)}  "
              f"({shown})")
    return 0


def group_by_family(problems: Sequence[Problem]) -> dict[str, list[Problem]]:
    """Problems by family, families in order of first appearance."""
    groups: dict[str, list[Problem]] = {}
    for problem in problems:
        groups.setdefault(problem.family, []).append(problem)
    return groups


def _reference(args: argparse.Namespace) -> Reference:
    """The reference planner of --label-iterations, --label-seeds (and --seed for `problems label`)."""
    return Reference(iterations=args.label_iterations, seeds=args.label_seeds, seed=getattr(args, "reference_seed", 1))


def cmd_problems_generate(args: argparse.Namespace) -> int:
    """fluidbench problems generate FAMILY: seeded scene files with non-trivial, labelled queries."""
    from fluidbench.studies.families import generate_family

    if args.queries < 1:
        raise InputError("command line", "--queries", f"must be an integer >= 1, got {args.queries!r}")
    from fluidbench.studies.families import check_shapes, family_name

    try:
        shapes = check_shapes(args.family, tuple(args.shapes.split(",")))
    except ValueError as error:
        raise InputError("command line", "--shapes", str(error)) from None
    out = Path(args.out) if args.out else Path("problems") / family_name(args.family, args.dof, shapes)
    bar = progress_bar(args.count, unit="scene")
    paths = generate_family(args.family, args.count, args.seed, out, queries=args.queries, reference=_reference(args),
                            dof=args.dof, shapes=shapes,
                            keep_trivial=args.keep_trivial, progress=lambda _: bar.update())
    bar.close()
    problems = load_problems(paths)
    tiers = Counter(str(q.tier) for p in problems for q in p.queries if q.tier is not None)
    total = sum(len(p.queries) for p in problems)
    unsolvable = sum(q.solvable is False for p in problems for q in p.queries)
    counts = ", ".join([f"{tiers[t]} {t}" for t in TIERS if tiers[t]] + [f"{unsolvable} unsolvable"])
    labels = f"{total} queries: {counts}" if args.family != "dynamic" else f"{total} queries, unlabelled"
    print(f"{len(paths)} {args.family} scenes written to {out}/ ({labels})")
    return 0


def cmd_problems_label(args: argparse.Namespace) -> int:
    """fluidbench problems label FILE_OR_DIR...: add solvable, witness and tier where queries lack them."""
    problems = load_problems(args.file_or_dir)  # every file loads before any is written
    reference = _reference(args)
    bar = progress_bar(sum(needs_labels(q) for p in problems for q in p.queries), unit="query label")
    for problem in problems:
        done = label_file(problem, reference, progress=bar.update)
        count = f"{done.labelled} quer{'y' if done.labelled == 1 else 'ies'} labelled"
        line = f"{done.path}: {count}" if done.labelled else f"{done.path}: nothing to label"
        if done.no_witness:
            line += f"; no witness found for {', '.join(done.no_witness)} (labelled solvable by the file)"
        print(line)
    bar.close()
    return 0


def _add_reference_flags(parser: argparse.ArgumentParser) -> None:
    """--label-iterations and --label-seeds: the reference planner that labels queries (docs/problems.md)."""
    parser.add_argument("--label-iterations", type=int, default=100_000, metavar="N",
                        help="reference planner (RRTConnect) iterations per solve, ~10 s (default 100000)")
    parser.add_argument("--label-seeds", type=int, default=10, metavar="K",
                        help="reference solves per solvable query; the shortest simplified path is the witness "
                             "(default 10)")


def add_problems(sub: argparse._SubParsersAction) -> None:
    """`fluidbench problems generate|label` and their flags."""
    problems = sub.add_parser("problems", help="problem families")
    problems_sub = problems.add_subparsers(dest="problems_command", required=True)
    generate = problems_sub.add_parser("generate", help="write N seeded scenes of a family with non-trivial labelled "
                                                        "queries")
    generate.add_argument("family", choices=FAMILIES, help="problem family")
    generate.add_argument("--count", type=int, default=50, help="number of scenes (default 50)")
    generate.add_argument("--seed", type=int, default=1, help="scene i uses seed + i (default 1)")
    generate.add_argument("--dof", type=int, default=3, choices=range(2, 8), metavar="N",
                          help="links of the arm, 2-7, total reach as the 3-link arms' (default 3; docs/problems.md)")
    generate.add_argument("--shapes", default="wall,box",
                          help="obstacle kinds of the mixed family: wall and any of box, disk, polygon, comma-separated "
                               "(default wall,box)")
    generate.add_argument("--out", help="output folder (default problems/FAMILY)")
    generate.add_argument("--queries", type=int, default=10,
                          help="non-trivial solvable random queries per scene (default 10)")
    generate.add_argument("--keep-trivial", action="store_true",
                          help="also write the trivial queries drawn (tier trivial; not counted in --queries)")
    _add_reference_flags(generate)
    generate.set_defaults(func=cmd_problems_generate)
    label = problems_sub.add_parser("label", help="add solvable, witness and tier to queries that lack them "
                                                  "(files rewritten in place)")
    label.add_argument("file_or_dir", nargs="+", metavar="FILE_OR_DIR", help="problem files or folders")
    label.add_argument("--seed", dest="reference_seed", metavar="N", type=int, default=1,
                       help="the reference planner's first seed (default 1)")
    _add_reference_flags(label)
    label.set_defaults(func=cmd_problems_label)


def add_list(sub: argparse._SubParsersAction) -> None:
    """`fluidbench list` and its flags."""
    lst = sub.add_parser("list", help="list planner presets and problems (grouped by family)")
    lst.add_argument("--problems", action="store_true", help="one line per problem instead of one per family")
    lst.set_defaults(func=cmd_list)
