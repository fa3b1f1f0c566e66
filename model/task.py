r"""The interface every task implements; the core (train, evaluate, plots) knows only this.

A task is one way of turning a build's shards into a learning problem: the paper's STP
(:mod:`model.stp`), its MTP (:mod:`model.mtp`), and whatever the registry
(:mod:`model.registry`) lists next. The core calls, in this order:

1. :meth:`Task.load` a build folder into a :class:`TaskData` (its samples, its splits);
2. :meth:`Task.batches` over the row numbers of a split: an iterable of :class:`TaskBatch`;
3. :meth:`Task.network` for a model name, :meth:`Task.baseline` for the reference row;
4. per batch :meth:`Task.forward`, then :meth:`Task.loss` (the mean over
   :meth:`Task.weight` units, which the core uses to average an epoch) and
   :meth:`Task.positions` (what the metric of :mod:`model.metrics` is taken of);
5. :meth:`Task.draw_scenes` for ``ngsim plot --kind scenes``.

Leaves import the core's helpers (``model.shards``, ``model.arrow``, ``model.metrics``,
``model.results``, ``model.plotstyle``, ``model.networks``...), never its entry points
(``model.train``, ``model.evaluate``, ``model.plots``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Protocol

import torch
from torch import Tensor

from model.baseline import ConstantVelocity
from model.errors import ModelError
from model.metrics import Mixture, weighted_mse
from model.results import Evaluation


class TaskData(Protocol):
    """What the core reads of a loaded build (a task's tensors hold more)."""

    split_names: tuple[str, ...]
    history_step_s: float
    future_step_s: float

    @property
    def num_samples(self) -> int:
        """Samples in the build."""
        ...

    @property
    def future_points(self) -> int:
        """Future points ``T_f`` of each target."""
        ...

    def split_index(self, name: str) -> Tensor:
        """Row numbers (int64) of the samples of split ``name``, in shard order."""
        ...


class TaskBatch(Protocol):
    r"""What the core reads of a batch: ``M`` predicted targets over ``B`` samples.

    - ``y`` :math:`(M, T_f, 2)` the targets' futures, ft
    - ``y_mask`` :math:`(M, T_f)` bool, the future steps that exist, or :obj:`None` (all)
    - ``target_rows`` :math:`(M,)` each target's sample (row number in the build)
    - ``target_slot`` :math:`(M,)` each target's place within its sample (0 in STP)
    """

    y: Tensor
    y_mask: Tensor | None

    @property
    def num_graphs(self) -> int:
        """Samples ``B``."""
        ...

    @property
    def num_targets(self) -> int:
        """Targets ``M``."""
        ...

    @property
    def target_rows(self) -> Tensor:
        """Row number in the build of each target's sample."""
        ...

    @property
    def target_slot(self) -> Tensor:
        """Each target's place within its sample."""
        ...

    def to(self, device: torch.device | str, non_blocking: bool = False) -> TaskBatch:
        """The same batch on ``device``."""
        ...


class BatchLoader(Protocol):
    """Batches over some rows of a build; ``generator`` is set by the core once per epoch."""

    generator: torch.Generator | None

    def __len__(self) -> int:
        """Batches per pass."""
        ...

    def __iter__(self) -> Any:
        """The batches, a fresh permutation each pass when shuffling."""
        ...


class Task(ABC):
    """One task: how its shards load and batch, its network, its loss, its scenes.

    Subclasses set :attr:`name` (the manifest's ``task`` and the registry key) and implement
    the abstract methods; the defaults fit a network called as ``net(x, edge_index,
    target_index)`` that returns point predictions in ft, trained on the released code's
    weighted MSE (:func:`model.metrics.weighted_mse`).
    """

    #: The manifest's ``task`` value and the registry key.
    name: ClassVar[str]
    #: Model names :meth:`network` accepts (the first is the default).
    models: ClassVar[tuple[str, ...]] = ("gr", "g", "r")
    #: Task options with their defaults: recorded in ``config.json``, part of resuming.
    options: ClassVar[Mapping[str, Any]] = {}
    #: Prefix of the PNG file names ``ngsim plot`` writes for this task.
    plot_prefix: ClassVar[str] = ""
    #: The batch size of validation and evaluation passes (no gradients, so larger).
    eval_batch_size: ClassVar[int] = 512
    #: Options a recipe that offsets from the baseline sets (:mod:`model.recipe`): the
    #: baseline's extrapolation already holds what they would add.
    offset_options: ClassVar[Mapping[str, Any]] = {}
    #: How the tables name a model of this task (beside the core's GR, G, R, CV).
    labels: ClassVar[Mapping[str, str]] = {}

    # ------------------------------------------------------------------------- data
    @abstractmethod
    def load(self, data_dir: Path) -> TaskData:
        """Read the build in ``data_dir`` (a ModelError when it is not this task's build)."""

    @abstractmethod
    def batches(
        self,
        data: TaskData,
        index: Tensor,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
    ) -> BatchLoader:
        """Batches over the samples at row numbers ``index`` of ``data``."""

    def num_targets(self, data: TaskData, index: Tensor) -> int:
        """Targets predicted over the samples at ``index`` (one per sample by default)."""
        return int(index.numel())

    # ---------------------------------------------------------------------- network
    @abstractmethod
    def network(
        self, model: str, future_points: int, options: Mapping[str, Any]
    ) -> torch.nn.Module:
        """A fresh network for model name ``model`` (one of :attr:`models`)."""

    def recipe_for(self, model: str) -> str | None:
        """The recipe ``model`` trains with when none is given (None: the core's default)."""
        return None

    def baseline(self, data: TaskData) -> torch.nn.Module:
        """The reference model of the tables (``cv``): constant velocity by default."""
        return ConstantVelocity(data.history_step_s, data.future_step_s, data.future_points)

    def check_options(self, options: Mapping[str, Any]) -> dict[str, Any]:
        """:attr:`options` updated by ``options`` (a ModelError naming an unknown one)."""
        unknown = sorted(set(options) - set(self.options))
        if unknown:
            known = ", ".join(self.options) or "none"
            raise ModelError(f"{self.name}: unknown option {unknown[0]!r} (known: {known})")
        return {**self.options, **options}

    # ------------------------------------------------------------------ computation
    def forward(self, net: torch.nn.Module, batch: Any) -> Tensor:
        """The network's output for a batch (whatever :meth:`loss` and :meth:`positions` read)."""
        return net(batch.x, batch.edge_index, batch.target_index)

    def loss(self, output: Tensor, batch: Any) -> Tensor:
        """The training loss of a batch: a mean over its :meth:`weight` units."""
        return weighted_mse(output, batch.y)

    def pretrain_loss(self, output: Any, batch: Any) -> Tensor:
        """The loss of a recipe's pre-training epochs (the task's :meth:`loss` by default)."""
        return self.loss(output, batch)

    def distribution(self, output: Any) -> Mixture | None:
        """The predicted distribution of an output, or :obj:`None` for point predictions."""
        return None

    def sample_keys(self, data: TaskData, rows: Tensor) -> dict[str, Any]:
        """Columns naming each sample at build ``rows`` (what a predictions file keys on)."""
        raise ModelError(f"the {self.name} task does not name its samples for a predictions file")

    def weight(self, batch: Any) -> int:
        """How many units :meth:`loss` averages over (the targets by default)."""
        return int(batch.num_targets)

    def input_points(self, batch: Any) -> Tensor:
        """The history points :math:`(..., 2)` the network reads, ft (what recipes standardise)."""
        return batch.x

    def positions(self, output: Tensor) -> Tensor:
        """Point predictions :math:`(M, T_f, 2)` in ft from the output (the output itself)."""
        return output

    # ------------------------------------------------------------------------ plots
    @abstractmethod
    def draw_scenes(
        self, data: TaskData, evaluation: Evaluation, num_scenes: int, path: Path
    ) -> Path:
        """Draw ``num_scenes`` samples of ``evaluation.split`` with its models' predictions."""

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}()"
