"""The PHMM's components over its demonstration (as paper 004's Figs. 4 and 6): for each
drink of the chosen demonstration, the F/T feature and the tilt rate over time, each sample
coloured by the state the forward variable gives it, with each state's mean for that drink's
theta (mu_i(theta) = W_i theta + mu_bar_i).

    python docs/results/phmm/components.py docs/results/phmm/learners/phmm.joblib \
        docs/results/phmm/components.png
"""

from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cbmc.data import drinks_set  # noqa: E402
from cbmc.learners.base import load_learner  # noqa: E402
from cbmc.learners.sequence_set import read_sequence_set  # noqa: E402


def main(model_path: str, out: str) -> None:
    learner = load_learner(model_path)
    names = set(learner.demonstrations_)
    pours = [p for p in read_sequence_set(drinks_set()).pours if p.name in names]
    model, rate = learner.model_, learner.rate_hz
    n_in = len(learner.features)
    columns = [*learner.features, "tilt rate [rad/s]"]
    fig, axes = plt.subplots(
        len(columns), len(pours), figsize=(3.2 * len(pours), 5.5), sharey="row", squeeze=False
    )
    colours = plt.get_cmap("tab10")
    for j, pour in enumerate(pours):
        data, theta = learner.encode(pour)
        gmr = model.regressor(theta if learner.parametric else None, range(n_in), [n_in])
        states = np.array([np.argmax(gmr.weights(x[:n_in])) for x in data])
        t = np.arange(len(data)) / rate
        means = model.means(theta if learner.parametric else None)
        for i, label in enumerate(columns):
            ax = axes[i, j]
            for k in range(model.n_states):
                mask = states == k
                ax.scatter(t[mask], data[mask, i], s=3, color=colours(k), label=f"state {k + 1}")
                ax.axhline(means[k, i], color=colours(k), lw=0.8, ls="--")
            if j == 0:
                ax.set_ylabel(label)
            if i == 0:
                ax.set_title(
                    f"drink {pour.attrs['drink']}, theta {theta[0]:.2f} N"
                    if learner.parametric
                    else f"drink {pour.attrs['drink']}"
                )
            if i == len(columns) - 1:
                ax.set_xlabel("time from the tilt [s]")
    axes[0, 0].legend(fontsize=7, markerscale=3)
    fig.suptitle(
        f"PHMM, {model.n_states} states (BIC), one demonstration: {pours[0].attrs['episode']}"
    )
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
