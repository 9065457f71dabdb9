"""Wall models of a scene: the paper's radii, periodic images, coverage of the FCL C-obstacle, inapplicable models."""


import numpy as np
import pytest

from fluidbench.planning.fluid.obstacles import ModelNotApplicable, build_models
from fluidbench.world.problem import load_problem, parse_problem
from tests import ROOT

PROBLEMS = ROOT / "problems"


@pytest.fixture(scope="module")
def paper():
    return load_problem(PROBLEMS / "paper_walls.toml")


def test_paper_walls_models_and_images(paper):
    models = build_models(paper, "exact")
    # right wall (beta = 0): one tip ball, one column; left wall (beta = pi): 8 tip images, 4 column images
    assert sorted(models.dims.tolist()) == [2] * 5 + [3] * 9
    assert len(models) == 14 == len(build_models(paper, "paper"))


def test_exact_models_cover_every_fcl_collision(paper):
    """Every FCL-invalid configuration lies inside some model (the models are conservative, never missing)."""
    models = build_models(paper, "exact")
    rng = np.random.default_rng(3)
    q = rng.uniform(paper.bounds.lower, paper.bounds.upper, size=(3000, 3))
    invalid = np.array([not paper.scene.is_valid(x) for x in q])
    inside = np.array([min(models.map(i).distance(x) for i in range(len(models))) < 0 for x in q])
    assert invalid.sum() > 100
    assert np.all(inside[invalid])
    # and they are tight: few valid configurations are inside (only the 25 mm inflation band)
    assert (inside & ~invalid).sum() / (~invalid).sum() < 0.03


def test_paper_models_are_much_more_conservative(paper):
    """docs/design.md: the paper's ellipsoid and column swallow many valid configurations."""
    rng = np.random.default_rng(3)
    q = rng.uniform(paper.bounds.lower, paper.bounds.upper, size=(2000, 3))
    valid = np.array([paper.scene.is_valid(x) for x in q])

    def inside_fraction(kind: str) -> float:
        models = build_models(paper, kind)
        inside = np.array([min(models.map(i).distance(x) for i in range(len(models))) < 0 for x in q[valid]])
        return inside.mean()

    assert inside_fraction("paper") > 5 * inside_fraction("exact")


def _problem(obstacles: str, links: str = "[1.0, 1.0, 1.0]") -> object:
    import tomllib

    text = f'name = "t"\n[arm]\nlinks = {links}\n{obstacles}\n[[queries]]\nname = "q"\nstart = [-1.5, -1.5, -1.5]\ngoal = [-1.4, -1.5, -1.5]\n'
    return parse_problem(tomllib.loads(text))


def test_box_in_paper_mode_and_reachable_joint1_are_not_applicable():
    box = _problem('[[obstacles]]\ntype = "box"\ncenter = [2.0, 1.5]\nsize = [0.3, 0.3]\n')
    with pytest.raises(ModelNotApplicable, match="paper has no box model"):
        build_models(box, "paper")
    base_box = _problem('[[obstacles]]\ntype = "box"\ncenter = [0.6, 0.0]\nsize = [0.2, 0.2]\n')
    with pytest.raises(ModelNotApplicable, match="link 1 can reach the box"):
        build_models(base_box, "exact")
    near = _problem('[[obstacles]]\ntype = "wall"\npoint = [0.8, 0.0]\nnormal = [-1.0, 0.0]\n')
    with pytest.raises(ModelNotApplicable, match="link 1 can reach"):
        build_models(near)


def test_free_space_gets_the_identity_model():
    models = build_models(_problem(""))
    assert models.names == ("free space",)
