"""warp-ep figures: every reproduced figure is written, non-blank, and indexed."""

import numpy as np

from warp_ep.figures import make_figures


def test_figures_are_real_and_indexed(tmp_path):
    import matplotlib.image as mpimg

    written = make_figures(tmp_path)
    names = {p.name for p in written}
    assert names == {"fig2_planning.png", "fig5_reach_snapshots.png", "fig6_via_point.png",
                     "fig7_path_speed.png", "fig5_reach_strobe.png", "fig6_desk_strobe.png",
                     "fig6_humanoid_table_strobe.png", "fig8_gait_eps.png", "fig9_walking.png",
                     "fig10_grasp.png", "fig10_grasp_forces.png",
                     "fig10_humanoid_grasp.png", "fig10_humanoid_grasp_forces.png"}
    index = (tmp_path / "index.md").read_text()
    images = {}
    for path in written:
        assert path.name in index
        img = mpimg.imread(path)
        assert img.shape[0] > 200 and img.shape[1] > 200
        assert img[..., :3].std() > 0.05  # not blank
        images[path.name] = img
    a, b = images["fig5_reach_snapshots.png"], images["fig6_via_point.png"]
    assert a.shape != b.shape or np.abs(a - b).mean() > 0.01  # different runs look different
    a, b = images["fig10_grasp.png"], images["fig10_humanoid_grasp.png"]
    assert a.shape != b.shape or np.abs(a - b).mean() > 0.01
