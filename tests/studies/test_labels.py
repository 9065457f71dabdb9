"""fluidbench.studies.labels: the reference labels (solvable, witness, tier) and `problems label`'s file rewrite
(docs/problems.md "Witnesses and tiers")."""

import math
import shutil
import tomllib

import numpy as np
import pytest

from fluidbench.studies.labels import Label, Labeller, Reference, label_file, needs_labels
from fluidbench.world.difficulty import Tier, detour_ratio, tier_of
from fluidbench.world.problem import Query, load_problem, parse_problem
from tests import ROOT

FAST = Reference(iterations=5000, seeds=3)
PAPER = load_problem(ROOT / "problems" / "paper_walls.toml")
EXAMPLE = ROOT / "docs" / "examples" / "wall_and_box.toml"


@pytest.fixture(scope="module")
def labeller():
    return Labeller(PAPER, FAST)


def test_a_straight_line_feasible_query_is_trivial_with_the_segment_as_witness(labeller):
    start, goal = np.full(3, -1.5), np.array([-1.2, -1.5, -1.7])
    label = labeller.label(start, goal)
    assert label == Label(True, Tier.TRIVIAL, label.witness)
    np.testing.assert_array_equal(label.witness, [start, goal])


def test_the_paper_query_gets_a_strictly_valid_witness_and_the_tier_of_its_detour(labeller):
    query = PAPER.query("paper")
    label = labeller.label(query.start, query.goal)
    assert label.solvable and label.tier != Tier.TRIVIAL
    assert PAPER.scene.path_valid(label.witness, PAPER.resolution_rad / 10)  # FCL on every strict state
    np.testing.assert_array_equal(label.witness[[0, -1]], [query.start, query.goal])
    assert label.tier == tier_of(False, detour_ratio(label.witness, query.start, query.goal, PAPER.bounds.wrap))
    again = Labeller(PAPER, FAST).label(query.start, query.goal)  # seeded: the same witness, bit for bit
    assert again.tier == label.tier and np.array_equal(again.witness, label.witness)


def test_the_witness_is_the_shortest_of_the_seeds():
    query = PAPER.query("paper")
    one = Labeller(PAPER, Reference(iterations=5000, seeds=1)).label(query.start, query.goal)
    three = Labeller(PAPER, FAST).label(query.start, query.goal)
    length = lambda path: float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))  # noqa: E731
    assert length(three.witness) <= length(one.witness)


def test_a_query_across_the_slab_link_1_cannot_leave_is_unsolvable():
    """Walls at x = +-0.5 m: link 1 (1 m) points up or down, never sideways, so up -> down has no path."""
    walls = ('[[obstacles]]\ntype = "wall"\npoint = [0.5, 0.0]\nnormal = [-1.0, 0.0]\n'
             '[[obstacles]]\ntype = "wall"\npoint = [-0.5, 0.0]\nnormal = [1.0, 0.0]\n')
    up, down = [math.pi / 2] * 3, [-math.pi / 2] * 3
    problem = parse_problem(tomllib.loads(f'name = "slab"\n[arm]\nlinks = [1.0, 1.0, 1.0]\n{walls}[[queries]]\n'
                                          f'name = "q"\nstart = {up}\ngoal = {down}\n'))
    label = Labeller(problem, Reference(iterations=2000, seeds=2)).label(np.array(up), np.array(down))
    assert label == Label(False) and label.fields() == {"solvable": False}


def test_needs_labels():
    q = Query("q", [0.0, 0.0], [0.1, 0.0])
    assert needs_labels(q) and not needs_labels(Query("q", q.start, q.goal, solvable=False))
    assert needs_labels(Query("q", q.start, q.goal, solvable=True))
    assert not needs_labels(Query("q", q.start, q.goal, True, Tier.TRIVIAL, [q.start, q.goal]))


def test_label_file_materialises_random_queries_and_is_idempotent(tmp_path):
    path = tmp_path / "example.toml"
    shutil.copy(EXAMPLE, path)
    path.write_text("# my scene\n" + path.read_text(encoding="utf-8"), encoding="utf-8")
    before = load_problem(path)
    done = label_file(before, FAST)
    assert done.labelled == 7 and done.no_witness == ()
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# my scene\n") and "random_queries" not in tomllib.loads(text)
    after = load_problem(path)
    assert [q.name for q in after.queries] == [q.name for q in before.queries]
    for old, new in zip(before.queries, after.queries):
        np.testing.assert_array_equal(old.start, new.start)
        np.testing.assert_array_equal(old.goal, new.goal)
        assert not needs_labels(new) and new.solvable and (new.tier is not None) == (new.witness is not None)
    assert label_file(after, FAST).labelled == 0 and path.read_text(encoding="utf-8") == text


def test_label_file_completes_a_witness_and_keeps_a_solvable_label_it_cannot_prove(tmp_path):
    """`w` has a witness: it gets its tier and solvable = true; `q` (up -> down across link 1's slab) is labelled
    solvable by the file but has no path: it keeps its label, named in no_witness; nothing changes the second time."""
    up, down = [math.pi / 2] * 3, [-math.pi / 2] * 3
    path = tmp_path / "slab.toml"
    path.write_text(
        'name = "slab"\n[arm]\nlinks = [1.0, 1.0, 1.0]\n[[obstacles]]\ntype = "wall"\npoint = [0.5, 0.0]\n'
        'normal = [-1.0, 0.0]\n[[obstacles]]\ntype = "wall"\npoint = [-0.5, 0.0]\nnormal = [1.0, 0.0]\n'
        f'[[queries]]\nname = "q"\nstart = {up}\ngoal = {down}\nsolvable = true\n'
        '[[queries]]\nname = "w"\nstart = [1.5, 1.5, 1.5]\ngoal = [1.6, 1.5, 1.4]\n'
        'witness = [[1.5, 1.5, 1.5], [1.6, 1.5, 1.4]]\n', encoding="utf-8")
    reference = Reference(iterations=2000, seeds=1)
    done = label_file(load_problem(path), reference)
    assert (done.labelled, done.no_witness) == (1, ("q",))
    q, w = load_problem(path).queries
    assert q.solvable and q.witness is None and (w.solvable, w.tier) == (True, Tier.TRIVIAL)
    text = path.read_text(encoding="utf-8")
    assert label_file(load_problem(path), reference) == type(done)(path, 0, ("q",))
    assert path.read_text(encoding="utf-8") == text
