"""Training `WindowCNN` with PyTorch; the trained network leaves as numpy arrays (see `cnn`).

Imported only by `WindowCNN.fit`, after PyTorch has been found.

A training can keep a *checkpoint* after every epoch (`train`'s ``checkpoint``): one ``.npz``
file of plain arrays — the network's and Adam's tensors, the random generators' states — and a
JSON header (the epoch reached, the learning-rate schedule's and the optimiser's settings, and
fingerprints of the training's settings and data). Not ``torch.save``: that is a pickle, and
loading a pickle runs code. A stopped training given the same checkpoint goes on from the last
epoch it finished, to the same weights as one that never stopped.
"""
from __future__ import annotations

import hashlib
import json
import os
import warnings
from pathlib import Path

import numpy as np

CHECKPOINT_VERSION = 1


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


def _mirror(torch, x, gen):
    """A random half of the batch ``x`` (NCHW) mirrored left to right, the rest as it is:
    ``(the batch, which were mirrored)``."""
    flip = torch.rand(x.shape[0], generator=gen) < 0.5
    return torch.where(flip[:, None, None, None], x.flip(-1), x), flip


def _augment(torch, x, gen, mirror=False):
    """Random affine warp of both channels, contrast and noise on the grey one (NCHW); with
    ``mirror``, a random half of the batch mirrored left to right first."""
    F = torch.nn.functional
    n = x.shape[0]
    if mirror:
        x, _ = _mirror(torch, x, gen)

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


INIT_SAMPLE = 4096
"""Windows whose convolution outputs set the batch norms of a network that starts from trained
weights (`load_weights`)."""


def load_weights(net, weights: dict, rows, inputs: np.ndarray, torch) -> None:
    """Start the `_network` ``net`` from ``weights`` in `cnn.forward`'s layout (a trained
    network's, batch norms folded in): the convolutions and dense layers take them, and each
    batch norm is set to the mean and variance of its convolution's outputs on ``inputs``
    (n, 2, h, w), so that it passes them through unchanged: in evaluation exactly (the network
    computes what ``weights`` do), in training nearly (a batch's own statistics are near those).
    ``rows[i]``: the row of ``weights``' output layer that class i of ``net`` takes, or -1 for a
    class those weights lack (its row keeps its random start)."""
    with torch.no_grad():
        for i, conv in enumerate(net.convs):
            conv.weight.copy_(torch.from_numpy(np.asarray(weights[f"conv{i + 1}.w"], np.float32)
                                               .reshape(conv.weight.shape)))
            conv.bias.copy_(torch.from_numpy(np.asarray(weights[f"conv{i + 1}.b"], np.float32)))
        net.dense.weight.copy_(torch.from_numpy(np.asarray(weights["dense.w"], np.float32).T))
        net.dense.bias.copy_(torch.from_numpy(np.asarray(weights["dense.b"], np.float32)))
        out_w, out_b = np.asarray(weights["out.w"], np.float32), np.asarray(weights["out.b"], np.float32)
        for i, r in enumerate(rows):
            if r >= 0:
                net.out.weight[i] = torch.from_numpy(out_w[:, r])
                net.out.bias[i] = float(out_b[r])
        x = torch.from_numpy(np.ascontiguousarray(inputs, dtype=np.float32))
        for conv, norm in zip(net.convs, net.norms):
            z = conv(x)
            mean = z.mean(dim=(0, 2, 3)).double()
            var = z.double().var(dim=(0, 2, 3), unbiased=False)
            norm.running_mean.copy_(mean.float())
            norm.running_var.copy_(var.float())
            norm.weight.copy_(torch.sqrt(var + norm.eps).float())
            norm.bias.copy_(mean.float())
            x = torch.nn.functional.max_pool2d(torch.relu(z), 2)  # the norm passes z through


def _fingerprint(est, windows, y, n_classes) -> dict:
    """What a checkpoint must match to be resumed: the settings that shape the training and a
    digest of its data (the windows as float32, whatever their dtype: the same windows are the
    same training)."""
    h = hashlib.blake2b(digest_size=16)
    for i in range(0, len(windows), 65536):  # no float32 copy of them all
        h.update(np.ascontiguousarray(windows[i:i + 65536], dtype=np.float32).reshape(-1).view(np.uint8))
    h.update(np.ascontiguousarray(y, dtype=np.int64).tobytes())
    init = None
    if est.init is not None:  # the weights a fine-tuning starts from are part of the training
        g = hashlib.blake2b(digest_size=16)
        for name in sorted(est.init["weights"]):
            g.update(name.encode() + np.ascontiguousarray(est.init["weights"][name], np.float32).tobytes())
        g.update(json.dumps(list(est.init["classes"])).encode())
        init = g.hexdigest()
    return {
        "settings": {"channels": [int(c) for c in est.channels], "hidden": int(est.hidden),
                     "epochs": int(est.epochs), "batch_size": int(est.batch_size),
                     "learning_rate": float(est.learning_rate), "weight_decay": float(est.weight_decay),
                     "augment": bool(est.augment), "mirror": bool(est.mirror), "random_state": int(est.random_state),
                     "window_shape": [int(v) for v in est.window_shape_], "n_classes": int(n_classes),
                     **({"init": init} if init is not None else {})},
        "data": {"shape": [len(windows), 2, *(int(v) for v in est.window_shape_)], "digest": h.hexdigest()},
    }


def save_checkpoint(path: Path, epoch, losses, fingerprint, net, opt, sched, gen, torch) -> None:
    """Write the training's state after ``epoch`` epochs to ``path`` (atomically: a stop while
    writing leaves the previous checkpoint)."""
    arrays = {f"net/{k}": v.detach().cpu().numpy() for k, v in net.state_dict().items()}
    state = opt.state_dict()
    for i, st in state["state"].items():
        for k, v in st.items():
            arrays[f"opt/{i}/{k}"] = v.detach().cpu().numpy() if torch.is_tensor(v) else np.asarray(v)
    arrays["rng/generator"] = gen.get_state().numpy()
    arrays["rng/torch"] = torch.get_rng_state().numpy()
    header = {"format": "handcoach-cnn-checkpoint", "version": CHECKPOINT_VERSION, "epoch": int(epoch),
              "losses": [float(v) for v in losses], "fingerprint": fingerprint,
              "param_groups": state["param_groups"], "scheduler": sched.state_dict()}
    arrays["header"] = np.array(json.dumps(header))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def load_checkpoint(path: Path, fingerprint, net, opt, sched, gen, torch):
    """Restore a `save_checkpoint` file into the training's objects: ``(epoch, losses)``, or
    None when ``path`` is missing or holds another training (other settings or data: it is
    then started over, with a note on stderr). A file that is not a checkpoint is an error."""
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        header = json.loads(str(arrays.pop("header")))
    except Exception as exc:  # noqa: BLE001 - a zip or JSON error, named with the file below
        raise ValueError(f"{path}: not a CNN training checkpoint ({type(exc).__name__}: {exc}); "
                         f"delete it to start the training over.") from None
    if header.get("format") != "handcoach-cnn-checkpoint" or header.get("version") != CHECKPOINT_VERSION:
        raise ValueError(f"{path}: not a CNN training checkpoint of this version (format "
                         f"{header.get('format')!r}, version {header.get('version')!r}; expected "
                         f"'handcoach-cnn-checkpoint' {CHECKPOINT_VERSION}); delete it to start over.")
    if header.get("fingerprint") != fingerprint:
        old = header.get("fingerprint") or {}
        what = [k for k in ("settings", "data") if old.get(k) != fingerprint[k]]
        warnings.warn(f"{path}: a checkpoint of another training (its {' and '.join(what) or 'header'} "
                      f"differ); starting this one over", stacklevel=3)
        return None
    net.load_state_dict({k[4:]: torch.from_numpy(v) for k, v in arrays.items() if k.startswith("net/")})
    state: dict = {}
    for k, v in arrays.items():
        if k.startswith("opt/"):
            _, i, name = k.split("/", 2)
            state.setdefault(int(i), {})[name] = torch.from_numpy(v)
    opt.load_state_dict({"state": state, "param_groups": header["param_groups"]})
    sched.load_state_dict(header["scheduler"])
    gen.set_state(torch.from_numpy(arrays["rng/generator"]))
    torch.set_rng_state(torch.from_numpy(arrays["rng/torch"]))
    return int(header["epoch"]), list(header["losses"])


def train(est, windows: np.ndarray, y: np.ndarray, n_classes: int, torch, checkpoint=None) -> dict:
    """Fit the network of ``est`` (a `WindowCNN`) on flattened ``windows`` (n, h*w: grey levels,
    0 = background; uint8 or float32) and class indices ``y``; returns its weights in
    `cnn.forward`'s layout. Each batch's windows become the network's input
    (`cnn.window_inputs`) as the batch is drawn, so the training holds the windows as they are
    and no ``(n, 2, h, w)`` float32 array of them all (`benchmarks/bench_cnn_memory.py --fit`);
    the inputs are the same, window for window, as those of all the windows at once.

    ``checkpoint``: a ``.npz`` path written after every epoch; if it holds this training (same
    settings and data) stopped part way, the training goes on from its last epoch."""
    from tqdm.auto import tqdm

    from handcoach.gestures.cnn import window_inputs

    torch.manual_seed(int(est.random_state))
    gen = torch.Generator().manual_seed(int(est.random_state))
    net = _network(torch, tuple(est.channels), int(est.hidden), est.window_shape_, n_classes)
    windows = np.ascontiguousarray(windows)
    shape = tuple(est.window_shape_)
    if est.init is not None:
        rows = [est.init["classes"].index(str(c)) if str(c) in est.init["classes"] else -1 for c in est.classes_.tolist()]
        sample = np.random.default_rng(int(est.random_state)).permutation(len(windows))[:INIT_SAMPLE]
        load_weights(net, est.init["weights"], rows, window_inputs(windows[np.sort(sample)], shape), torch)

    def X(b):  # the network's input of the windows ``b`` (an index tensor)
        return torch.from_numpy(window_inputs(windows[b.numpy()], shape))

    X.n = len(windows)
    Y = torch.from_numpy(y.astype(np.int64))
    counts = np.bincount(y, minlength=n_classes).astype(np.float64)
    weight = torch.tensor(len(y) / (n_classes * np.maximum(counts, 1)), dtype=torch.float32)
    opt = torch.optim.Adam(net.parameters(), lr=est.learning_rate / 3, weight_decay=est.weight_decay)
    bs = int(est.batch_size)
    steps = int(est.epochs) * -(-X.n // bs)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=est.learning_rate, total_steps=steps)
    loss_fn = torch.nn.CrossEntropyLoss(weight=weight)
    start, losses = 0, []
    if checkpoint is not None:
        checkpoint = Path(checkpoint)
        fingerprint = _fingerprint(est, windows, y, n_classes)
        resumed = load_checkpoint(checkpoint, fingerprint, net, opt, sched, gen, torch)
        if resumed is not None:
            start, losses = resumed
    net.train()
    with tqdm(total=int(est.epochs), initial=start, desc="CNN epochs", unit="epoch",
              disable=not est.progress) as bar:
        if losses:
            bar.set_postfix(loss=f"{losses[-1]:.3f}", resumed=start)

        def augment(xb, yb):
            return (_augment(torch, xb, gen, mirror=est.mirror) if est.augment else xb), yb

        def saved(epoch):
            if checkpoint is not None:
                save_checkpoint(checkpoint, epoch + 1, losses, fingerprint, net, opt, sched, gen, torch)

        _epochs(torch, net, X, Y, loss_fn, augment, opt, sched, gen, bs, range(start, int(est.epochs)), losses, bar, saved)
    net.eval()
    return export(net, est.window_shape_)


def _epochs(torch, net, X, Y, loss_fn, augment, opt, sched, gen, bs, epochs, losses, bar, after_epoch=None):
    """The training loop: each epoch one pass over the inputs in random batches of ``bs``
    (``augment(xb, yb)`` -> the batch the net sees); its mean loss appended to ``losses``.
    ``X``: the inputs (a tensor), or a function of a batch's indices giving its inputs, with
    their number as ``X.n``."""
    n = X.n if callable(X) else len(X)
    for epoch in epochs:
        order = torch.randperm(n, generator=gen)
        total = 0.0
        for i in range(0, n, bs):
            b = order[i:i + bs]
            xb, yb = augment(X(b) if callable(X) else X[b], Y[b])
            loss = loss_fn(net(xb), yb)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += loss.item() * len(b)
        losses.append(total / n)
        if after_epoch is not None:
            after_epoch(epoch)
        bar.update(1)
        bar.set_postfix(loss=f"{losses[-1]:.3f}")


def train_regression(inputs, targets, channels, hidden, epochs, seed, progress, torch, batch_size=128,
                     learning_rate=3e-3, weight_decay=1e-4):
    """Fit `_network` with ``targets.shape[1]`` outputs to ``targets`` (n, k) float32 on
    ``inputs`` (n, 2, h, w) by a smooth L1 loss (`localiser`'s box offsets); the only
    augmentation is a left-right mirror, which negates the first target (the x offset).
    Returns ``(weights in cnn.forward's layout, the epochs' mean losses)``."""
    from tqdm.auto import tqdm

    torch.manual_seed(int(seed))
    gen = torch.Generator().manual_seed(int(seed))
    h, w = inputs.shape[2:]
    net = _network(torch, tuple(channels), int(hidden), (h, w), targets.shape[1])
    X = torch.from_numpy(np.ascontiguousarray(inputs, dtype=np.float32))
    Y = torch.from_numpy(np.ascontiguousarray(targets, dtype=np.float32))
    opt = torch.optim.Adam(net.parameters(), lr=learning_rate / 3, weight_decay=weight_decay)
    steps = int(epochs) * -(-len(X) // batch_size)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=learning_rate, total_steps=steps)

    def loss_fn(out, yb):
        return torch.nn.functional.smooth_l1_loss(out, yb, beta=0.1)

    def mirror(xb, yb):
        xb, flip = _mirror(torch, xb, gen)
        yb = yb.clone()
        yb[flip, 0] = -yb[flip, 0]
        return xb, yb

    losses = []
    net.train()
    with tqdm(total=int(epochs), desc="localiser epochs", unit="epoch", disable=not progress) as bar:
        _epochs(torch, net, X, Y, loss_fn, mirror, opt, sched, gen, batch_size, range(int(epochs)), losses, bar)
    net.eval()
    return export(net, (h, w)), losses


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
