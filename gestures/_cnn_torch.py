"""Training `WindowCNN` with PyTorch; the trained network leaves as numpy arrays (see `cnn`).

Imported only by `WindowCNN.fit`, after PyTorch has been found.
"""
from __future__ import annotations

import numpy as np


def _network(torch, channels, hidden, window_shape, n_classes):
    nn = torch.nn
    c1, c2, c3 = channels
    h, w = window_shape

    class Net(nn.Module):
        def __init__(self):
            super().__init__()
            self.convs = nn.ModuleList([nn.Conv2d(2, c1, 5, padding=2), nn.Conv2d(c1, c2, 3, padding=1),
                                        nn.Conv2d(c2, c3, 3, padding=1)])
            self.norms = nn.ModuleList([nn.BatchNorm2d(c) for c in channels])
            self.dense = nn.Linear(c3 * (h // 8) * (w // 8), hidden)
            self.drop = nn.Dropout(0.3)
            self.out = nn.Linear(hidden, n_classes)

        def forward(self, x):
            for conv, norm in zip(self.convs, self.norms):
                x = torch.nn.functional.max_pool2d(torch.relu(norm(conv(x))), 2)
            return self.out(self.drop(torch.relu(self.dense(x.flatten(1)))))

    return Net()


def _augment(torch, x, gen):
    """Random affine warp of both channels, contrast and noise on the grey one (NCHW)."""
    F = torch.nn.functional
    n = x.shape[0]

    def u(lo, hi, *shape):
        return torch.rand(*shape, generator=gen) * (hi - lo) + lo

    scale, rot = u(0.85, 1.15, n), u(-0.2, 0.2, n)
    theta = torch.zeros(n, 2, 3)
    theta[:, 0, 0] = scale * torch.cos(rot)
    theta[:, 0, 1] = -scale * torch.sin(rot)
    theta[:, 1, 0] = scale * torch.sin(rot)
    theta[:, 1, 1] = scale * torch.cos(rot)
    theta[:, :, 2] = u(-0.15, 0.15, n, 2)
    grid = F.affine_grid(theta, list(x.shape), align_corners=False)
    x = F.grid_sample(x, grid, align_corners=False)
    grey = x[:, :1] * u(0.7, 1.3, n, 1, 1, 1) + 0.2 * torch.randn(x[:, :1].shape, generator=gen) * x[:, 1:]
    return torch.cat([grey, x[:, 1:]], dim=1)


def train(est, inputs: np.ndarray, y: np.ndarray, n_classes: int, torch) -> dict:
    """Fit the network of ``est`` (a `WindowCNN`) on ``inputs`` (n, 2, h, w) and class indices
    ``y``; returns its weights in `cnn.forward`'s layout."""
    from tqdm.auto import tqdm

    torch.manual_seed(int(est.random_state))
    gen = torch.Generator().manual_seed(int(est.random_state))
    net = _network(torch, tuple(est.channels), int(est.hidden), est.window_shape_, n_classes)
    X = torch.from_numpy(np.ascontiguousarray(inputs))
    Y = torch.from_numpy(y.astype(np.int64))
    counts = np.bincount(y, minlength=n_classes).astype(np.float64)
    weight = torch.tensor(len(y) / (n_classes * np.maximum(counts, 1)), dtype=torch.float32)
    opt = torch.optim.Adam(net.parameters(), lr=est.learning_rate / 3, weight_decay=est.weight_decay)
    bs = int(est.batch_size)
    steps = int(est.epochs) * -(-len(X) // bs)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=est.learning_rate, total_steps=steps)
    loss_fn = torch.nn.CrossEntropyLoss(weight=weight)
    net.train()
    with tqdm(range(int(est.epochs)), desc="CNN epochs", unit="epoch", disable=not est.progress) as bar:
        for _ in bar:
            order = torch.randperm(len(X), generator=gen)
            total = 0.0
            for i in range(0, len(X), bs):
                b = order[i:i + bs]
                xb = _augment(torch, X[b], gen) if est.augment else X[b]
                loss = loss_fn(net(xb), Y[b])
                opt.zero_grad()
                loss.backward()
                opt.step()
                sched.step()
                total += loss.item() * len(b)
            bar.set_postfix(loss=f"{total / len(X):.3f}")
    net.eval()
    return export(net, est.window_shape_)


def export(net, window_shape) -> dict:
    """The weights of a trained `_network` in `cnn.forward`'s layout (batch norms folded)."""
    w = {}
    t = {k: v.detach().cpu().numpy().astype(np.float64) for k, v in net.state_dict().items()}
    for i, name in enumerate(("conv1", "conv2", "conv3")):
        cw, cb = t[f"convs.{i}.weight"], t[f"convs.{i}.bias"]
        g, beta = t[f"norms.{i}.weight"], t[f"norms.{i}.bias"]
        mean, var = t[f"norms.{i}.running_mean"], t[f"norms.{i}.running_var"]
        s = g / np.sqrt(var + net.norms[i].eps)
        w[f"{name}.w"] = (cw * s[:, None, None, None]).reshape(cw.shape[0], -1)  # (c_out, c_in*k*k)
        w[f"{name}.b"] = (cb - mean) * s + beta
    w["dense.w"] = t["dense.weight"].T  # NCHW flattened, as forward flattens
    w["dense.b"] = t["dense.bias"]
    w["out.w"] = t["out.weight"].T
    w["out.b"] = t["out.bias"]
    return {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in w.items()}
