import numpy as np
import pytest
import torch

from wgripper.gripper.design import DesignSpace
from wgripper.learn.gen import GEN, DeepSets, grid_nodes, soft_nn_weights
from wgripper.learn.points import FLAG_OBJECT, finger_cloud, finger_flags, pad_samples
from wgripper.learn.train import metrics, roc_auc


def _inputs(u, objects):
    pad = torch.tensor(pad_samples(4, 6), device=u.device)
    fingers = finger_cloud(u, DesignSpace(), pad)
    pts = torch.cat([fingers, objects], 1)
    flags = torch.tensor(np.concatenate([finger_flags(24), np.full(objects.shape[1], FLAG_OBJECT)]),
                         device=u.device).expand(len(u), -1)
    return pts, flags


def test_grid_edges_and_attention_rows_sum_to_one():
    pos, edges = grid_nodes((3, 2, 4))
    assert pos.shape == (24, 3)
    # 6-neighbour grid: (2*2*4 + 3*1*4 + 3*2*3) undirected edges, both directions.
    assert edges.shape[1] == 2 * (2 * 2 * 4 + 3 * 1 * 4 + 3 * 2 * 3)
    w = soft_nn_weights(torch.randn(5, 7, 3) * 0.05, pos, torch.tensor(5.0))
    torch.testing.assert_close(w.sum(-1), torch.ones(5, 7))


@pytest.mark.parametrize("point_pool", [True, False])
def test_gen_prediction_gradient_reaches_the_design_and_matches_fd(point_pool, torch_device):
    torch.manual_seed(0)
    model = GEN(hidden=16, steps=2, point_pool=point_pool).double().to(torch_device)
    space = DesignSpace()
    rng = np.random.default_rng(0)
    u0 = rng.uniform(0.2, 0.8, (1, space.size))
    obj = torch.tensor(rng.normal(0, 0.02, (1, 30, 3)), device=torch_device)
    d = torch.tensor([0.5], dtype=torch.float64, device=torch_device)

    def success(u):
        pts, fl = _inputs(u, obj)
        return torch.sigmoid(model(pts.double(), fl, d)).sum()

    u = torch.tensor(u0, device=torch_device, requires_grad=True)
    success(u).backward()
    g = u.grad.cpu().numpy()[0]
    assert np.abs(g).max() > 0
    eps = 1e-3
    for k in (0, 13, 27, 44):
        up, um = u0.copy(), u0.copy()
        up[0, k] += eps
        um[0, k] -= eps
        fd = (success(torch.tensor(up, device=torch_device)).item()
              - success(torch.tensor(um, device=torch_device)).item()) / (2 * eps)
        assert abs(fd - g[k]) <= 1e-3 * max(1.0, abs(fd)) + 1e-5, (k, fd, g[k])


def test_node_adaptation_moves_only_node_positions():
    from wgripper.learn.train import adapt_nodes

    class FakeBatches:
        def __init__(self):
            g = torch.Generator().manual_seed(0)
            self.pts = torch.randn(40, 20, 3, generator=g) * 0.03
            self.flags = torch.randint(0, 3, (40, 20), generator=g)
            self.d = torch.rand(40, generator=g)
            self.y = (torch.rand(40, 2, generator=g) > 0.5).float()

        def get(self, idx):
            return self.pts[idx], self.flags[idx], self.d[idx], self.y[idx]

    model = GEN(hidden=16, steps=2)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    adapt_nodes(model, FakeBatches(), np.arange(40), steps=5, batch=16)
    after = model.state_dict()
    assert not torch.equal(before["node_pos"], after["node_pos"])
    for k in before:
        if k != "node_pos":
            torch.testing.assert_close(before[k], after[k], rtol=0, atol=0)
    with pytest.raises(ValueError, match="node positions"):
        adapt_nodes(DeepSets(hidden=8), FakeBatches(), np.arange(40), steps=1)


def test_metrics_against_hand_computed_values():
    y = np.array([0, 0, 1, 1, 1, 0], bool)
    p = np.array([0.1, 0.6, 0.7, 0.8, 0.4, 0.2])
    m = metrics(y, p)
    assert m["accuracy"] == pytest.approx(4 / 6)
    assert m["balanced_accuracy"] == pytest.approx((2 / 3 + 2 / 3) / 2)
    # AUC: pairs (pos, neg) ranked right: 0.7, 0.8 beat all three negatives; 0.4 beats 0.1 and 0.2.
    assert roc_auc(y, p) == pytest.approx(8 / 9)
    assert np.isnan(roc_auc(np.ones(3, bool), np.array([0.1, 0.2, 0.3])))
