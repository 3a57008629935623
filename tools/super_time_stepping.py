#!/usr/bin/python3
"""Would super-time-stepping cut the diffusion voidage's sub-steps? A modal check, no solver.

    /usr/bin/python3 tools/super_time_stepping.py

The shipped integration (rust-core/src/voidage/smoothing.rs) takes n = ceil(tau / dtau_max)
equal explicit Euler sub-steps, dtau_max = 0.9 x the stability limit. On a uniform cubic grid
(h = 1, Gamma = 1, zero flux) every Fourier mode of the field is an eigenvector of the discrete
Laplacian with eigenvalue -lambda, lambda in [0, 12] (7-point stencil), and n sub-steps multiply
it by P(lambda) = prod_j (1 - dtau_j lambda); the smoothing the model stands for, exp(tau L),
multiplies it by exp(-tau lambda). A PCM field is a sum of near-point sources (one cell holds
the whole volume of a d/h = 2 sphere, solid fraction 4.19), so its high modes are as strong as
its low ones and what a scheme leaves of them shows up as peaks and negative cells.

Super-time-stepping (Alexiades, Amiez and Gremaud 1996) takes n Euler sub-steps of unequal
lengths, dtau_j = dtau_max / ((nu - 1) cos((2j - 1) pi / (2n)) + 1 + nu), which together reach
up to about n^2 dtau_max: P is then a damped Chebyshev polynomial. Each sub-step costs what a
shipped one does (same sweep, another scalar), so the stages saved are the time saved. This
prints, for the bandwidths of the dense scene (b d / h = 2 sqrt(tau)), the shipped scheme's
largest modal error max |P - exp(-tau lambda)| and, for each smaller n, the best over nu.
"""
import math

LAMBDA_MAX = 12.0  # the 7-point Laplacian's largest eigenvalue on a cubic grid, h = 1
DTAU_MAX = 0.9 * 2.0 / LAMBDA_MAX  # STABILITY_SAFETY x the explicit limit
SAMPLES = [LAMBDA_MAX * i / 4000 for i in range(4001)]
NUS = [0.001, 0.003, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5]


def modal_error(substeps, tau):
    """max over lambda of |prod (1 - dtau_j lambda) - exp(-tau lambda)|."""
    worst = 0.0
    for lam in SAMPLES:
        p = 1.0
        for d in substeps:
            p *= 1.0 - d * lam
        worst = max(worst, abs(p - math.exp(-tau * lam)))
    return worst


def chebyshev_substeps(n, nu, tau):
    """Alexiades' n sub-steps with damping nu, scaled to end at tau; None if they cannot."""
    steps = [
        DTAU_MAX / ((nu - 1.0) * math.cos((2 * j - 1) * math.pi / (2 * n)) + 1.0 + nu)
        for j in range(1, n + 1)
    ]
    total = sum(steps)
    if total < tau:
        return None
    return [d * tau / total for d in steps]


def main():
    print("| b d / h | tau / h^2 | shipped: sub-steps, modal error | "
          "fewest super-time-steps with an error <= the shipped one's | "
          "best error with 2/3 of the shipped sub-steps |")
    print("|---|---|---|---|---|")
    for width in [3.0, 4.0, 6.0]:  # b = 1.5, 2, 3 at d/h = 2
        tau = width * width / 4.0
        n_shipped = math.ceil(tau / DTAU_MAX)
        shipped = modal_error([tau / n_shipped] * n_shipped, tau)
        fewest = None
        best_at = {}
        for n in range(2, n_shipped):
            errors = [
                (modal_error(s, tau), nu)
                for nu in NUS
                if (s := chebyshev_substeps(n, nu, tau)) is not None
            ]
            if not errors:
                continue
            best_at[n] = min(errors)
            if fewest is None and best_at[n][0] <= shipped:
                fewest = n
        two_thirds = best_at.get(math.ceil(2 * n_shipped / 3))
        print(f"| {width:g} | {tau:.2f} | {n_shipped}, {shipped:.3f} | "
              f"{fewest if fewest else 'none'} | "
              f"{two_thirds[0]:.3f} (nu {two_thirds[1]:g})" + " |")


if __name__ == "__main__":
    main()
