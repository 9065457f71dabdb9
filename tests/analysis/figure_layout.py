"""A figure's layout as a reviewer checks it (the figure tests of tests/analysis)."""

from matplotlib.figure import Figure
from matplotlib.transforms import Bbox


def layout_problems(fig: Figure) -> list[str]:
    """What a reviewer would object to in fig's layout, after drawing it: a legend over any axes, a figure title
    over any axes, panel title or legend, overlapping or repeated tick labels on a log axis."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    axes = [ax for ax in fig.axes if ax.get_visible()]

    def clash(a: Bbox, b: Bbox) -> bool:
        inter = Bbox.intersection(a, b)
        return inter is not None and inter.width > 1 and inter.height > 1

    problems = []
    legends = list(fig.legends) + [ax.get_legend() for ax in axes if ax.get_legend() is not None]
    for legend in legends:
        box = legend.get_window_extent(renderer)
        problems += [f"legend over axes {i}" for i, ax in enumerate(axes) if clash(box, ax.get_window_extent(renderer))]
    title = fig._suptitle
    if title is not None and title.get_text():
        box = title.get_window_extent(renderer)
        for i, ax in enumerate(axes):
            if clash(box, ax.get_window_extent(renderer)) or clash(box, ax.title.get_window_extent(renderer)):
                problems.append(f"figure title over axes {i}")
        problems += [f"figure title over legend {i}" for i, legend in enumerate(legends)
                     if clash(box, legend.get_window_extent(renderer))]
    for i, ax in enumerate(axes):
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            if axis.get_scale() != "log":
                continue
            labels = [t for t in axis.get_ticklabels(which="both") if t.get_visible() and t.get_text()]
            texts = [t.get_text() for t in labels]
            if len(set(texts)) != len(texts):
                problems.append(f"axes {i} {name}: repeated tick labels {texts}")
            boxes = [t.get_window_extent(renderer) for t in labels]
            problems += [f"axes {i} {name}: tick labels {texts[j]} and {texts[k]} overlap"
                         for j in range(len(boxes)) for k in range(j + 1, len(boxes)) if clash(boxes[j], boxes[k])]
    return problems
