r"""Tutorial 8: HodgeRank, a ranking from pairwise comparisons and how inconsistent they are.

Teams play some of their possible matches; ``flows[e]`` for the game ``(i, j)`` is by how
much ``j`` beat ``i``. HodgeRank (Jiang, Lim, Yao, Ye 2011) is the Hodge decomposition of that
edge flow on the clique complex of the "who played whom" graph (:func:`dec.hodgerank`):

    flows = grad s  +  curl part  +  harmonic part

``s`` are least-squares scores (the global ranking), the curl part is local inconsistency
(cyclic triangles: a beats b beats c beats a) and the harmonic part is global inconsistency
(cycles no triangle fills). The parts are orthogonal in the weighted inner product, so their
energies add up to the energy of the flows.

We generate a tournament from hidden strengths, add noise and a few upsets, and check that
the scores recover the order of the strengths.

Run: ``python docs/tutorials/t08_hodgerank.py``
"""

import numpy as np

import dec

rng = np.random.default_rng(7)
n_teams = 20
strength = np.sort(rng.normal(0, 1, n_teams))          # team i has strength strength[i]
games = np.array([(i, j) for i in range(n_teams) for j in range(i + 1, n_teams)
                  if rng.random() < 0.4])
games[::2] = games[::2, ::-1]                          # home/away: both orientations occur
i, j = games.T
margin = strength[j] - strength[i] + 0.3 * rng.standard_normal(len(games))
played = rng.integers(1, 4, len(games)).astype(float)  # repeated games count as weight
res = dec.hodgerank(games, margin, weights=played)

# the scores order the teams as the hidden strengths do (Spearman rank correlation)
rank_true = np.argsort(np.argsort(strength[res.nodes]))
rank_found = np.argsort(np.argsort(res.scores))
rho = np.corrcoef(rank_true, rank_found)[0, 1]
print(f"{n_teams} teams, {len(games)} games, {res.complex.n_simplices(2)} triangles; "
      f"Spearman rho(scores, strengths) = {rho:.3f}")
print("energy fractions: " + ", ".join(f"{k} {v:.3f}" for k, v in res.fractions.items()))
assert rho > 0.9
assert abs(sum(res.fractions.values()) - 1) < 1e-12     # orthogonal parts
assert res.report.passed and res.report.harmonic_dim == res.report["b_k"]

# a pure upset cycle is all curl; a 4-cycle without triangles is all harmonic
cyc = dec.hodgerank([[0, 1], [1, 2], [2, 0]], [1.0, 1.0, 1.0])
ring = dec.hodgerank([[0, 1], [1, 2], [2, 3], [3, 0]], [1.0, 1.0, 1.0, 1.0])
print(f"3-cycle: curl share {cyc.fractions['curl']:.3f}; 4-cycle: harmonic share "
      f"{ring.fractions['harmonic']:.3f}")
assert cyc.fractions["curl"] > 1 - 1e-12 and ring.fractions["harmonic"] > 1 - 1e-12
print("RESULT t08: HodgeRank scores recover the strengths, energies add up")
