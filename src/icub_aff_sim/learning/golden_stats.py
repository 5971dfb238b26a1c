"""The statistics of a golden file's comparison: numerical noise told from a change.

A trial's contacts amplify a last-bit difference (another CPU's kernels, a 1e-9 m nudge
of the object) into centimetres, so such trials scatter about the golden ones with no
preferred direction, and the network trained on them predicts a few bins differently.
Where the trials differ, each trial is paired with the golden trial of the same id (the
same seed, hence the same placement), and each group of trials (all, and per action,
manipulator and object) is judged two ways, at a family-wise false alarm rate of 1 %
(Bonferroni):

- direction: Wilcoxon's signed-rank test of the differences along the cell's mean
  motion (further or shorter) and across it: noise has no preferred direction, a
  longer draw does;
- reach: the golden file knows which of its trials do not amplify numerical noise (its
  noise probe, written with the golden file: each trial simulated again with its
  object nudged by golden.PROBE_NUDGE); noise moves few of them, a change of the
  physics (a heavier object) moves many, whatever their direction.

Golden files whose trials cannot be paired (another seed) fall back to each cell's
mean in units of its sampling error (:data:`CELL_Z`, :data:`GROUP_Z`).
"""

from __future__ import annotations

import numpy as np

#: A cell's mean moved when |z| exceeds this: 96 cell-axis tests of the paper config at
#: a family-wise false alarm rate under 1 % (Bonferroni, two-sided: 3.9).
CELL_Z = 4.0
#: A group's pooled Z (per action, manipulator, object and axis: 24 tests on the paper
#: config) beyond this is a change: 1 % family-wise (Bonferroni, two-sided: 3.48).
GROUP_Z = 3.5
#: Smallest standard error of a cell's mean [m]: a cell that never moves (draws that
#: miss) has sd 0, and a 1 mm displacement is not an effect anyone reads (the effect
#: bins are 2.5-3.5 cm wide).
SE_FLOOR = 0.001
#: Paired trials whose effects differ by less than this [m] count as the same trial (the
#: signed-rank test drops them): 0.1 mm is far below anything an effect bin reads.
SAME_TRIAL = 1e-4
#: Paired trials are the same trial's when their initial positions (drawn from the seed
#: alone, before any physics) agree within this [m].
SAME_PLACEMENT = 1e-6
#: Family-wise false alarm rate of the paired tests (all of a comparison's groups).
FAMILY_ALPHA = 0.01

#: A golden trial is *stable* when the probe's nudge moved its effect less than this [m]:
#: it does not amplify numerical noise.
STABLE = 1e-9
#: Share of stable trials that another CPU's kernels still move by SAME_TRIAL or more
#: (paper run, two probes: 3 of 136 and 3 of 148, about 2 %), doubled for margin: a
#: group's stable trials moving beyond it (one-sided binomial test) is a change, as a
#: 20 % heavier pear moves 58 of the 148 (58 of the pear's 65).
NOISE_MOVES_STABLE = 0.05



def signed_rank_z(d: np.ndarray) -> float:
    """Wilcoxon's signed-rank statistic of the differences ``d`` as a z score (normal
    approximation, average ranks for ties); 0 for none."""
    d = d[np.abs(d) >= SAME_TRIAL]
    n = len(d)
    if n == 0:
        return 0.0
    order = np.argsort(np.abs(d), kind="stable")
    ranks = np.empty(n)
    ranks[order] = np.arange(1, n + 1)
    a = np.abs(d)
    for v in np.unique(a):  # ties share their average rank
        tie = a == v
        if tie.sum() > 1:
            ranks[tie] = ranks[tie].mean()
    w = ranks[d > 0].sum()
    mean, var = n * (n + 1) / 4, n * (n + 1) * (2 * n + 1) / 24
    return float((w - mean) / np.sqrt(var))


def paired_shifts(current: dict, golden: dict, cells: dict) -> tuple[list[str], float] | None:
    """Groups whose paired trials moved beyond numerical noise (see the module docstring);
    also the strongest group's statistic over its threshold. None when the trials cannot
    be paired (other placements: another seed or noise config). ``cells``: the golden
    file's effect summary (each cell's mean gives its trials' direction of motion)."""
    from scipy.stats import binom, norm

    common = sorted(set(current) & set(golden))
    if not common:
        return None
    c = np.asarray([current[t][:4] for t in common])
    g = np.asarray([golden[t][:4] for t in common])
    if np.abs(c[:, :2] - g[:, :2]).max() > SAME_PLACEMENT:
        return None
    probe = np.asarray([golden[t][4] if len(golden[t]) > 4 else np.nan for t in common])
    d = c[:, 2:] - g[:, 2:]
    # each trial's difference along its cell's mean motion (further / shorter) and across it
    along, across = np.empty(len(common)), np.empty(len(common))
    groups: dict[str, list[int]] = {"all trials": []}
    for i, t in enumerate(common):
        m, o, a, _ = t.rsplit("-", 3)  # a generated tool's name may hold "-"
        mean = np.asarray(cells.get(f"{m}/{o}/{a}", {}).get("mean", [1.0, 0.0]), dtype=float)
        u = mean / np.linalg.norm(mean) if np.linalg.norm(mean) > SE_FLOOR else np.array([1.0, 0.0])
        along[i], across[i] = d[i] @ u, d[i] @ (-u[1], u[0])
        for name in ("all trials", f"action {a}", f"manipulator {m}", f"object {o}"):
            groups.setdefault(name, []).append(i)
    moved = np.abs(d).max(axis=1) >= SAME_TRIAL
    stable = probe < STABLE  # nan (no probe) is not stable
    with_probe = bool(np.isfinite(probe).any())
    tests = len(groups) * (3 if with_probe else 2)
    z_crit = float(norm.isf(FAMILY_ALPHA / (2 * tests)))
    lines, worst = [], 0.0
    for name, idx in groups.items():
        for label, values in (("further", along), ("sideways", across)):
            z = signed_rank_z(values[idx])
            worst = max(worst, abs(z) / z_crit)
            if abs(z) > z_crit:
                shift = values[idx][moved[idx]]
                lines.append(f"effects of {name}: {len(shift)} of {len(idx)} paired trials moved "
                             f"{label} by {np.median(shift) * 100:+.2f} cm at the median "
                             f"(signed-rank z {z:+.1f}, beyond {z_crit:.1f})")
        n = int(stable[idx].sum())
        if n:
            k = int((stable[idx] & moved[idx]).sum())
            p = float(binom.sf(k - 1, n, NOISE_MOVES_STABLE))
            worst = max(worst, float(norm.isf(max(p, 1e-300))) / z_crit if k else 0.0)
            if p < FAMILY_ALPHA / tests:
                lines.append(f"effects of {name}: {k} of its {n} trials that do not amplify "
                             f"numerical noise moved by {SAME_TRIAL * 1000:g} mm or more "
                             f"(noise moves at most {NOISE_MOVES_STABLE:.0%}; p {p:.1e})")
    for t in sorted(set(current) ^ set(golden)):
        lines.append(f"trial {t}: {'no longer' if t in golden else 'now'} ok")
    return lines, worst



def effect_shifts(current: dict, golden: dict) -> tuple[list[str], float]:
    """Cells and groups whose mean moved beyond their sampling error; also the largest |z|."""
    z: dict[tuple[str, int], float] = {}
    lines = []
    for key in sorted(set(current) & set(golden)):
        c, g = current[key], golden[key]
        for axis in (0, 1):
            se2 = (g["sd"][axis] ** 2 / max(g["n"], 1) + c["sd"][axis] ** 2 / max(c["n"], 1)
                   + SE_FLOOR**2)
            z[key, axis] = (c["mean"][axis] - g["mean"][axis]) / np.sqrt(se2)
            if abs(z[key, axis]) > CELL_Z:
                lines.append(f"effects {key} d{'xy'[axis]}: mean {g['mean'][axis] * 100:+.1f} -> "
                             f"{c['mean'][axis] * 100:+.1f} cm (z {z[key, axis]:+.1f}, beyond "
                             f"{CELL_Z:g})")
    groups: dict[tuple[str, int], list[float]] = {}
    for (key, axis), value in z.items():
        m, o, a = key.split("/")
        for name in (f"action {a}", f"manipulator {m}", f"object {o}"):
            groups.setdefault((name, axis), []).append(value)
    for (name, axis), values in sorted(groups.items()):
        pooled = float(np.sum(values) / np.sqrt(len(values)))
        if abs(pooled) > GROUP_Z:
            lines.append(f"effects of {name} d{'xy'[axis]}: pooled Z {pooled:+.1f} over "
                         f"{len(values)} cells (beyond {GROUP_Z:g})")
    for key in sorted(set(current) ^ set(golden)):
        lines.append(f"effects {key}: cell {'gone' if key in golden else 'new'}")
    worst = max((abs(v) for v in z.values()), default=0.0)
    return lines, worst


__all__ = [
    "CELL_Z",
    "FAMILY_ALPHA",
    "GROUP_Z",
    "NOISE_MOVES_STABLE",
    "SAME_PLACEMENT",
    "SAME_TRIAL",
    "SE_FLOOR",
    "STABLE",
    "effect_shifts",
    "paired_shifts",
    "signed_rank_z",
]
