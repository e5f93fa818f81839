"""Compiled kernels (numba) of the fast solver path: one HHT-α step of
:class:`~..linear_dynamics.LinearDynamics` in one call.

Same equations, same order of decisions as the numpy step (``LinearDynamics._step_numpy``;
equations in the docstring of :mod:`..linear_dynamics`), fused into loops so that each of the
n = 14 406 entries of the EN 50318 mesh is visited a few times per iterate instead of ~30
numpy passes: the HHT-α right-hand side (predictions, M t and K0 w in one pass over the nodes),
then per iterate of the fixed point the pseudo-force p(u) element by element (cables and taut
droppers: exact force minus its linearisation at x0, scattered to the nodes, together with
the droppers' exact-minus-linear remainder), the aerodynamic force (with wind), the banded
Cholesky forward and back substitution on the stored factor (the loops of LAPACK's dtbsv), and
the slack droppers' Woodbury correction evaluated at the dropper DOFs only (the active set
iterates on 6 entries per dropper; the full vector is formed once, when the set has settled).
Results equal the numpy path's to round-off (different summation order), tested.

Modules: :mod:`.codes` (status, wind modes, linearisation columns: pure Python, read by the
model too), :mod:`.banded` (the solves), :mod:`.forces` (M x, K0 x, the pseudo-force),
:mod:`.aerodynamics` (the aerodynamic force, twin of the model's), :mod:`.slack` (the slack
droppers' Woodbury correction), :mod:`.step` (the step), :mod:`.api` (their names in one
namespace: what :func:`..kernel_loader.load_kernels` returns).

Not imported by the model directly (but for :mod:`.codes`, which needs no numba, and this
file, which imports nothing): :mod:`..kernel_loader` loads the whole package from a
content-addressed copy in a user cache folder, so numba's on-disk cache (``cache=True``,
written next to the loaded files) survives the FMU's temporary unzip folder. Imports inside the
package are relative: the copy has another package name.
"""
