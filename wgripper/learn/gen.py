"""Graph Element Network (Alet et al., ICML 2019) in 3-D, and a point-set (DeepSets) baseline.

GEN: a grid of nodes over the grasp region. Input points (fingers and object, with a body flag) are
encoded by an MLP and written onto the nodes by attention, soft nearest neighbours
``softmax_nodes(-exp(s) * |x - p|^2)`` with a learnable log-sharpness s (docs/gen.md, "How the
original GEN works"); message passing runs over the grid edges with residual updates and LayerNorm;
the node states are read by the same attention at query points around the pinch centre and an MLP
(with the difficulty d) gives the logits of grasp and shake. Node positions are an ``nn.Parameter`` of their own (``node_pos``), so they can be
adapted while every weight stays frozen.
"""

from __future__ import annotations

import itertools
import math

import torch
from torch import nn

REGION = ((-0.075, 0.075), (-0.05, 0.05), (-0.07, 0.07))
"""Grasp region in the pinch frame [m] (x, y, z): both fingers open and the object around the pinch."""


def mlp(sizes: list[int], final_act: bool = False) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or final_act:
            layers.append(nn.SiLU())
    return nn.Sequential(*layers)


def grid_nodes(shape: tuple[int, int, int], region=REGION) -> tuple[torch.Tensor, torch.Tensor]:
    """Node positions [N, 3] of a regular grid and its 6-neighbour edges [2, E] (both directions)."""
    axes = [torch.linspace(lo, hi, n) if n > 1 else torch.tensor([(lo + hi) / 2]) for (lo, hi), n in zip(region, shape)]
    pos = torch.stack(torch.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    index = torch.arange(pos.shape[0]).reshape(shape)
    src, dst = [], []
    for axis in range(3):
        a = index.narrow(axis, 0, shape[axis] - 1).reshape(-1)
        b = index.narrow(axis, 1, shape[axis] - 1).reshape(-1)
        src += [a, b]
        dst += [b, a]
    return pos, torch.stack([torch.cat(src), torch.cat(dst)])


def soft_nn_weights(x: torch.Tensor, nodes: torch.Tensor, log_sharpness: torch.Tensor) -> torch.Tensor:
    """Attention of points x [..., P, 3] on nodes [N, 3]: softmax over nodes, shape [..., P, N]."""
    d2 = ((x * x).sum(-1, keepdim=True) + (nodes * nodes).sum(-1) - 2.0 * x @ nodes.transpose(-1, -2)).clamp(min=0.0)
    return torch.softmax(-torch.exp(log_sharpness) * d2, dim=-1)


class GEN(nn.Module):
    """Graph Element Network: point clouds -> (grasp logit, shake logit).

    Write: each node holds two attention-weighted poolings of the point encodings, the mean and a soft
    maximum (log of the attention-weighted sum of exponentials; a node far from every point holds
    nothing), plus the attended mass of finger and of object points. The soft maximum keeps the extreme
    point of a body near a node (the innermost finger point, the outermost object point), which a mean
    blurs. Message passing: ``steps`` rounds over the mesh edges, message MLP of (h_i, h_j, p_j - p_i)
    with its first layer factorised over nodes, mean aggregation, residual update and LayerNorm. Read:
    attention at query points around the pinch centre plus the mean and maximum over all nodes, the
    attended mass near the pinch, and d.

    ``point_pool`` also hands the decoder the mean and maximum of the point encodings over all input
    points, unmeshed: whole-body facts (how large, how heavy the object is) that attention onto a local
    mesh spreads over many nodes.
    """

    def __init__(self, grid: tuple[int, int, int] = (6, 3, 5), hidden: int = 64, steps: int = 4,
                 flags: int = 3, queries: int = 5, node_noise: float = 0.0, seed: int = 0,
                 point_pool: bool = True) -> None:
        super().__init__()
        pos, edges = grid_nodes(grid)
        if node_noise > 0:
            g = torch.Generator().manual_seed(seed)
            span = torch.tensor([hi - lo for lo, hi in REGION])
            pos = pos + node_noise / max(grid) * span * torch.randn(pos.shape, generator=g)
        self.node_pos = nn.Parameter(pos)
        self.register_buffer("edges", edges)
        spacing = min((hi - lo) / max(n - 1, 1) for (lo, hi), n in zip(REGION, grid))
        self.log_sharpness = nn.Parameter(torch.tensor(math.log(1.0 / spacing**2)))
        self.flags = flags
        self.encoder = mlp([3 + flags, hidden, hidden, hidden])
        self.write = mlp([2 * hidden + flags, hidden])
        self.msg_src = nn.Linear(hidden, hidden)
        self.msg_dst = nn.Linear(hidden, hidden, bias=False)
        self.msg_rel = nn.Linear(3, hidden, bias=False)
        self.msg_out = nn.Linear(hidden, hidden)
        self.update = mlp([2 * hidden, hidden, hidden])
        self.norm = nn.LayerNorm(hidden)
        self.steps = steps
        q = torch.tensor(list(itertools.product((-0.02, 0.02), (0.0,), (-0.02, 0.02))) + [(0.0, 0.0, 0.0)])[:queries]
        self.register_buffer("query_pos", q.float())
        self.point_pool = point_pool
        self.decoder = mlp([hidden * (q.shape[0] + 2 + 2 * point_pool) + 2, hidden, hidden, 2])

    def forward(self, points: torch.Tensor, flags: torch.Tensor, difficulty: torch.Tensor) -> torch.Tensor:
        """points [B, P, 3] (pinch frame, m), flags [B, P] int, difficulty [B] (m/s) -> logits [B, 2]."""
        return self.finish(self.scatter(points, flags), difficulty)

    def scatter(self, points: torch.Tensor, flags: torch.Tensor) -> dict[str, torch.Tensor]:
        """What a set of points writes onto the mesh, as sums over the points (shapes [B, ...]).

        Sums over disjoint sets of points add (``combine``), so the writes of bodies that do not change
        (an object in a fixed pose) are computed once, and those of many finger designs are paired with
        them cheaply: ``finish(combine(a, b), d)`` equals ``forward`` on the points of a and b together.
        """
        onehot = nn.functional.one_hot(flags, self.flags).to(points.dtype)
        enc = self.encoder(torch.cat([points / 0.05, onehot], -1))  # [B, P, H]
        w = soft_nn_weights(points, self.node_pos, self.log_sharpness)  # [B, P, N]
        top = enc.detach().amax(1, keepdim=True)  # [B, 1, H]: a constant shift for a stable exp
        return {
            "mass": w.sum(1),  # [B, N]
            "body_mass": torch.einsum("bpn,bpf->bnf", w, onehot),  # [B, N, flags]
            "enc_mass": torch.einsum("bpn,bph->bnh", w, enc),  # attention-weighted sum of the encodings
            "exp_mass": torch.einsum("bpn,bph->bnh", w, torch.exp(enc - top)),  # the same of exp(enc - top)
            "top": top,
            "enc_sum": enc.sum(1), "enc_max": enc.amax(1),  # [B, H]
            "count": torch.full(points.shape[:1], float(points.shape[1]), dtype=points.dtype, device=points.device),
        }

    def finish(self, parts: dict[str, torch.Tensor], difficulty: torch.Tensor) -> torch.Tensor:
        """Logits [B, 2] from the mesh writes of all points (``scatter``, ``combine``) and d [B]."""
        mass = parts["mass"]
        mean = parts["enc_mass"] / (mass.unsqueeze(-1) + 1.0)
        softmax_pool = torch.log(parts["exp_mass"] + 1e-4) + parts["top"]
        h = self.write(torch.cat([mean, softmax_pool, torch.log1p(parts["body_mass"])], -1))
        src, dst = self.edges
        rel = self.msg_rel((self.node_pos[src] - self.node_pos[dst]) / 0.05)  # [E, H]
        deg = torch.zeros(self.node_pos.shape[0], device=h.device, dtype=h.dtype).index_add_(
            0, dst, torch.ones_like(dst, dtype=h.dtype))
        # Node-major [N, B, H] while messages pass: gathering and adding whole rows per edge is faster
        # than indexing the middle dimension (an ascent step of 16 starts x 32 clouds 1.85x faster,
        # scripts/bench_surrogate.py; docs/benchmarks.md).
        h = h.transpose(0, 1)
        rel, inv_deg = rel.unsqueeze(1), 1.0 / deg.clamp(min=1)[:, None, None]
        for _ in range(self.steps):
            a, b = self.msg_src(h), self.msg_dst(h)  # first message layer, once per node
            msg = self.msg_out(nn.functional.silu(a.index_select(0, src) + b.index_select(0, dst) + rel))  # [E, B, H]
            agg = torch.zeros_like(h).index_add_(0, dst, msg) * inv_deg
            h = self.norm(h + self.update(torch.cat([h, agg], -1)))
        h = h.transpose(0, 1)
        rq = soft_nn_weights(self.query_pos, self.node_pos, self.log_sharpness)  # [Q, N]
        read = torch.einsum("qn,bnh->bqh", rq, h).flatten(1)
        # The fraction of input mass near the pinch tells the decoder how much object is in reach.
        near = torch.einsum("qn,bn->b", rq, mass).unsqueeze(-1) / parts["count"].unsqueeze(-1)
        pooled = [h.mean(1), h.amax(1)]
        if self.point_pool:
            pooled += [parts["enc_sum"] / parts["count"].unsqueeze(-1), parts["enc_max"]]
        return self.decoder(torch.cat([read, torch.cat(pooled, -1), torch.log1p(near), difficulty.unsqueeze(-1)], -1))


def combine(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The writes of two disjoint point sets as one (``GEN.scatter``, ``DeepSets.scatter``; broadcasting)."""
    out = {}
    for k in a:
        if k in ("enc_max", "pool_max"):
            out[k] = torch.maximum(a[k], b[k])
        elif k not in ("top", "exp_mass"):
            out[k] = a[k] + b[k]
    if "top" in a:  # soft-maximum sums, each relative to its own shift: rescale to the common one
        top = torch.maximum(a["top"], b["top"])
        out["top"] = top
        out["exp_mass"] = a["exp_mass"] * torch.exp(a["top"] - top) + b["exp_mass"] * torch.exp(b["top"] - top)
    return out


class DeepSets(nn.Module):
    """Point-set baseline without a mesh: per-point MLP, mean and max pooling, MLP with d."""

    def __init__(self, hidden: int = 64, flags: int = 3) -> None:
        super().__init__()
        self.flags = flags
        self.phi = mlp([3 + flags, hidden, hidden, hidden])
        self.rho = mlp([2 * hidden + 1, hidden, hidden, 2])

    def forward(self, points: torch.Tensor, flags: torch.Tensor, difficulty: torch.Tensor) -> torch.Tensor:
        return self.finish(self.scatter(points, flags), difficulty)

    def scatter(self, points: torch.Tensor, flags: torch.Tensor) -> dict[str, torch.Tensor]:
        """Sums over the points (as ``GEN.scatter``: those of disjoint sets ``combine``)."""
        onehot = nn.functional.one_hot(flags, self.flags).to(points.dtype)
        f = self.phi(torch.cat([points / 0.05, onehot], -1))
        return {"pool_sum": f.sum(1), "pool_max": f.amax(1),
                "count": torch.full(points.shape[:1], float(points.shape[1]), dtype=points.dtype, device=points.device)}

    def finish(self, parts: dict[str, torch.Tensor], difficulty: torch.Tensor) -> torch.Tensor:
        pooled = torch.cat([parts["pool_sum"] / parts["count"].unsqueeze(-1), parts["pool_max"]], -1)
        return self.rho(torch.cat([pooled, difficulty.unsqueeze(-1)], -1))


MODELS = {"gen": GEN, "deepsets": DeepSets}
