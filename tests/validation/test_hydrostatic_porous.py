"""Still water over a porous layer (issue: Darcy-Brinkman): pressure hydrostatic and continuous
across the layer's top, apparent density eps rho inside, no particle drifting out of the layer."""
import sys

import numpy as np

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
import isph_output  # noqa: E402

CASE = ROOT / "cases" / "hydrostatic_porous" / "in.hydrostatic_porous"
G, EPS, LAYER, R0 = 981.0, 0.49, 8.0, 0.5


def test_porous_layer_stays_hydrostatic(isphdem, tmp_path):
    run_script(isphdem, CASE, tmp_path, variables={"out": "out"})
    steps = isph_output.list_steps(tmp_path / "out")
    first, last = (isph_output.read_step(steps[k][2]) for k in (0, -1))
    fluid = last["kind"] == 0
    y = last["position"][fluid, 1]
    depth = y.max() - y
    below = depth > 0.5 * R0
    rel = np.abs(last["pressure"][fluid][below] - G * depth[below]) / (G * depth[below])
    print(f"porous layer: max relative pressure error {rel.max():.4f}")
    assert rel.max() < 0.02  # the bound
    inside = y < LAYER - 2.4 * 1.2 * R0  # more than a kernel support below the layer's top
    ratio = last["apparent_density"][fluid][inside] / EPS
    print(f"porous layer: apparent density / eps rho in [{ratio.min():.4f}, {ratio.max():.4f}]")
    assert np.abs(ratio - 1).max() < 0.01  # the bound
    f0 = first["kind"] == 0
    in_layer = set(first["id"][f0][first["position"][f0, 1] < LAYER])
    height = dict(zip(last["id"][fluid], y))
    highest = max(height[i] for i in in_layer)
    print(f"porous layer: highest particle that started in the layer at y = {highest:.3f}")
    assert highest < LAYER + R0  # no drift out of the layer beyond one spacing
