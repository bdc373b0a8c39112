"""The paper's figures from a run."""

import numpy as np

import finken
from finken import plots


def test_heatmap_counts_every_40hz_sample():
    r = finken.run("real-2", seed=1, duration=10.0, readings=False)
    ax = plots.heatmap(r)
    counts = np.asarray(ax.images[0].get_array())
    # 40 Hz from t = 0 to 10 s (end excluded), two copters, all inside the 4 x 3 m arena
    assert counts.sum() == 2 * 400
    assert counts.shape == (30, 40)  # 0.1 m cells: y rows, x columns


def test_report_writes_the_figures(tmp_path):
    r = finken.run("fig7-pair", seed=1, duration=20.0)
    files = plots.report(r, tmp_path)
    assert [f.name for f in files] == ["heatmap.png", "sonar_x.png", "sonar_y.png", "opposite.png"]
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 10_000
