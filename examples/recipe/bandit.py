"""A bandit for rewards that drift: discounted UCB (Garivier & Moulines, ALT 2011).

``examples/dt_max_bandit.py`` chooses Δt_max with it, in the manner of Chatterjee & Khardon
(NeurIPS 2025): each arm a candidate Δt_max with a model of its own, pulled to train that
model further, rewarded by what it then scores. The models improve as they train, so an arm's
reward drifts, and a bandit that averages all its past rewards alike would judge an arm by
what its model scored when it had barely trained. Discounted UCB weighs a reward observed
``k`` pulls ago by ``discount ** k``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class DiscountedUCB:
    """Discounted UCB over ``arms`` arms: each pull's index is the discounted mean plus a bonus.

    After ``t`` pulls, arm ``i``'s discounted count is ``N_i = Σ_s γ^(t-s) [I_s = i]`` and its
    discounted mean ``X_i = Σ_s γ^(t-s) X_s [I_s = i] / N_i``; its index is
    ``X_i + 2 B sqrt(ξ log(Σ_j N_j) / N_i)``, with ``γ`` the ``discount`` and ``ξ`` the
    ``exploration``. ``B`` bounds the rewards in Garivier & Moulines' analysis; the rewards here
    have no known bound, so ``B`` is the range of those observed so far (1 before two differ):
    the bonus is in the rewards' own units. An arm never pulled is pulled first, in order; ties
    go to the arm of lower index.

    Args:
        arms (int): how many arms.

    Keyword Args:
        discount (float, optional): ``γ`` in ``(0, 1]``; ``1`` is UCB1's plain means. Defaults
            to ``0.9``.
        exploration (float, optional): ``ξ > 0``. Defaults to ``0.6``.

    Examples:
        >>> from recipe.bandit import DiscountedUCB
        >>> bandit = DiscountedUCB(2, discount=0.5)
        >>> bandit.choose(), bandit.update(0, 1.0), bandit.choose()
        (0, None, 1)
        >>> bandit.update(1, 0.0)
        >>> bandit.counts, bandit.means()  # arm 0's one pull now weighs 0.5
        ([0.5, 1.0], [1.0, 0.0])
        >>> bandit.best()
        0
    """

    def __init__(self, arms: int, *, discount: float = 0.9, exploration: float = 0.6) -> None:
        if not (isinstance(arms, int) and arms >= 1):
            raise ValueError(f"arms must be a positive integer, got {arms!r}.")
        if not (isinstance(discount, (int, float)) and 0 < discount <= 1):
            raise ValueError(f"discount must be in (0, 1], got {discount!r}.")
        if (
            not (isinstance(exploration, (int, float)) and math.isfinite(exploration))
            or exploration <= 0
        ):
            raise ValueError(f"exploration must be a positive number, got {exploration!r}.")
        self.arms, self.discount, self.exploration = arms, float(discount), float(exploration)
        self.counts = [0.0] * arms  # discounted
        self.sums = [0.0] * arms  # discounted
        self.pulls = [0] * arms
        self.rewards: list[float] = []

    def update(self, arm: int, reward: float) -> None:
        """Record ``reward`` for a pull of ``arm``; every earlier pull weighs ``γ`` times less."""
        if not (isinstance(arm, int) and 0 <= arm < self.arms):
            raise ValueError(f"arm must be one of 0..{self.arms - 1}, got {arm!r}.")
        if not (isinstance(reward, (int, float)) and math.isfinite(reward)):
            raise ValueError(f"A reward must be a finite number, got {reward!r}.")
        self.counts = [self.discount * n for n in self.counts]
        self.sums = [self.discount * s for s in self.sums]
        self.counts[arm] += 1.0
        self.sums[arm] += float(reward)
        self.pulls[arm] += 1
        self.rewards.append(float(reward))

    def means(self) -> list[float | None]:
        """Each arm's discounted mean reward (``None`` for an arm never pulled)."""
        return [s / n if n > 0 else None for s, n in zip(self.sums, self.counts, strict=True)]

    def indices(self) -> list[float]:
        """Each arm's index: the discounted mean plus the bonus (``inf`` for an arm never pulled)."""
        total = sum(self.counts)
        span = max(self.rewards) - min(self.rewards) if self.rewards else 0.0
        scale = span if span > 0 else 1.0
        out = []
        for mean, n in zip(self.means(), self.counts, strict=True):
            if mean is None:
                out.append(math.inf)
                continue
            bonus = 2 * scale * math.sqrt(self.exploration * max(math.log(total), 0.0) / n)
            out.append(mean + bonus)
        return out

    def choose(self) -> int:
        """The arm to pull next: the highest index."""
        indices = self.indices()
        return max(range(self.arms), key=lambda i: (indices[i], -i))

    def best(self) -> int:
        """The arm of highest discounted mean (what the bandit proposes; ties to the lower index).

        Raises:
            ValueError: before any pull.
        """
        means = self.means()
        pulled = [i for i in range(self.arms) if means[i] is not None]
        if not pulled:
            raise ValueError("No arm has been pulled yet: there is no best arm.")
        return max(pulled, key=lambda i: (means[i], -i))

    @classmethod
    def replay(
        cls, arms: int, history: Sequence[tuple[int, float]], **kwargs: float
    ) -> DiscountedUCB:
        """The bandit after ``history``'s ``(arm, reward)`` pulls, in order (a resumed run's)."""
        bandit = cls(arms, **kwargs)
        for arm, reward in history:
            bandit.update(int(arm), float(reward))
        return bandit
