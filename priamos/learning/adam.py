"""Adam on one tensor: `torch.optim.Adam`'s arithmetic, without `torch.optim`'s start-up.

`torch.optim.Optimizer`'s methods are wrapped to keep torch's compiler (dynamo) off them, and
that wrapper imports the compiler the first time one is called: 1.5-2.5 s of every process
that learns a skill, more than importing torch itself (docs/speed.md). The learner trains one
weight tensor with the default settings, on the CPU; for that, `Adam.step` runs the operations
of torch's own single-tensor Adam (`torch.optim.adam._single_tensor_adam`, the path torch takes
for CPU tensors), in the same order on the same tensors, so the weights are the same bit for
bit (`tests/learning/test_adam.py` holds it against `torch.optim.Adam`).
"""

from __future__ import annotations

import torch


class Adam:
    """Adam (Kingma and Ba) on `param` with torch's defaults but the learning rate: betas
    (0.9, 0.999), eps 1e-8, no weight decay, no amsgrad."""

    def __init__(
        self, param: torch.Tensor, lr: float, betas: tuple[float, float] = (0.9, 0.999)
    ) -> None:
        if not lr >= 0:
            raise ValueError(f"lr: expected >= 0, got {lr!r}")
        self.param = param
        self.lr = float(lr)
        self.beta1, self.beta2 = (float(b) for b in betas)
        self.eps = 1e-8
        self.steps = 0.0  # torch keeps it in a float32 tensor: whole numbers, exact to 2^24
        self.exp_avg = torch.zeros_like(param, memory_format=torch.preserve_format)
        self.exp_avg_sq = torch.zeros_like(param, memory_format=torch.preserve_format)

    def zero_grad(self) -> None:
        """Forget the gradient (torch's default, `set_to_none=True`)."""
        self.param.grad = None

    @torch.no_grad()
    def step(self) -> None:
        """One update from `param.grad`, as `torch.optim.Adam.step` makes it."""
        grad = self.param.grad
        if grad is None:
            return
        self.steps += 1.0
        self.exp_avg.lerp_(grad, 1 - self.beta1)
        self.exp_avg_sq.mul_(self.beta2).addcmul_(grad, grad, value=1 - self.beta2)
        bias_correction1 = 1 - self.beta1**self.steps
        bias_correction2 = 1 - self.beta2**self.steps
        step_size = self.lr / bias_correction1
        bias_correction2_sqrt = bias_correction2**0.5
        denom = (self.exp_avg_sq.sqrt() / bias_correction2_sqrt).add_(self.eps)
        self.param.addcdiv_(self.exp_avg, denom, value=-step_size)
