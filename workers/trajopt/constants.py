"""Constants of the problem (10) transcription: scales, smoothing, fixed weights."""

import numpy as np

#: Scale of the wrench variables: ŵ = w / WRENCH_SCALE ([N] ×3, [N·m] ×3).
WRENCH_SCALE = np.array([100.0, 100.0, 100.0, 10.0, 10.0, 10.0])
#: ε [N] of the smoothed tangential force norm √(f_t² + ε²) ≥ |f_t| in the friction
#: cone (conservative by ε; an active contact then carries f_n ≥ ε/μ).
FRICTION_EPS = 0.5
#: Sharpness β [1/m] of the soft-min over a collision group (bias ≤ log(n)/β).
SOFTMIN_BETA = 500.0
#: Weight of the joint-posture pull towards the warm start, per knot [1/rad²].
W_POSTURE = 1e-3
#: Bound of every scaled wrench variable, |ŵ_j| ≤ 20 (2000 N, 200 N·m).
WRENCH_BOUND = 20.0
