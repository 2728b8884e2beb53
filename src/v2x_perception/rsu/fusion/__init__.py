"""Multi-vehicle object fusion at the RSU (a package: :mod:`.covariance`,
:mod:`.association`, :mod:`.fuser`, :mod:`.station_store`).

One cycle (:meth:`Fuser.fuse`):

1. **Time alignment.** Every station's objects are predicted to the common fusion stamp with
   the constant-velocity model (position covariance grows by ``vel_cov * dt^2``).
2. **Gating.** Candidate pairs come from a uniform grid of cells one pre-gate radius wide
   (radius bounded by the largest covariance so no pair inside the gate is missed; KD-trees
   where the grid does not apply); a pair is kept if both objects have the
   same class, come from different stations and their squared Mahalanobis distance
   ``d^T (P_i + P_j)^-1 d`` is below the chi-square quantile (2 dof, ``gate_probability``).
3. **Association.** Gated pairs form a graph; each connected component is one object, unless
   it holds two objects of one station (a station's own tracks are distinct objects, so they
   must never merge): there only mutual nearest neighbours per station pair stay linked, and
   what still holds a station twice is split greedily, closest pairs first, never joining
   two clusters that share a station. Equal distances are decided by the input rows (smaller
   row first), never by the order in which pairs were found. One pedestrian seen by two cars
   thus becomes one fused object, and no duplicate tracks arise (carma-platform's pain point
   #2266).
4. **Covariance Intersection.** The vehicles' errors are correlated (shared maps, GNSS, the
   same object seen from similar places), so their estimates are combined with CI,
   ``P^-1 = w P_a^-1 + (1-w) P_b^-1``, which is consistent for any unknown cross-correlation.
   ``w`` minimises the trace or the determinant of ``P``; for 2x2 matrices both optima are
   closed-form (roots of a quadratic), so CI is vectorised over all clusters. Clusters of more
   than two members are fused sequentially in (station, object id) order. Position and velocity
   are fused separately, each with its own ``w``.
5. **Stable ids.** A fused object keeps last cycle's id when one of its sources was part of that
   fused object (majority vote, vectorised with sorted int64 source keys); otherwise it takes the
   id of a vanished fused object of the same class within the gate (Hungarian assignment via
   ``scipy.optimize.linear_sum_assignment``); otherwise it gets a new id.

:class:`StationStore` keeps the latest list of each station and expires silent stations.
"""

from v2x_perception.rsu.fusion.covariance import (chi2_quantile_2dof, ci_omega,  # noqa: F401
                                                  covariance_intersection, mahalanobis2, regularise)
from v2x_perception.rsu.fusion.fuser import FusedObjects, Fuser, FusionConfig  # noqa: F401
from v2x_perception.rsu.fusion.station_store import (StationEntry, StationStore, ego_batch,  # noqa: F401
                                                     ego_batches)
