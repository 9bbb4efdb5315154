"""Layout of the float64 parameter vector shared by the elastoplastic kernels.

One vector per material (built by ``materials.parameter_vector(spec)``):

======  ==========================================================================
index   meaning
======  ==========================================================================
0       model id: VON_MISES, TRESCA, CAM_CLAY (``yield_surfaces``)
1       STOL, relative local error of the Sloan substepping
2       FTOL, |f| / scale accepted after drift correction (scale Su, or pc^2 for MCC)
3       integration: EXPLICIT, IMPLEX or IMPLICIT
4       time increment of the current step (set by the constitutive bridge; IMPLEX)
5-8     elasticity: Hencky (lambda, G, -, -); Houlsby (kappa*, alpha, G0, p0)
9-13    yield/hardening: J2/Tresca (Su, H, theta_T, -, -);
        Cam clay (M, lambda*, pc0, Lode flag, -)
14      1: compute the tangent, 0: stress only (residual evaluations; set by the bridge)
======  ==========================================================================
"""

P_MODEL, P_STOL, P_FTOL, P_INTEGRATION, P_DT = 0, 1, 2, 3, 4
P_ELASTIC = 5
P_YIELD = 9
P_TANGENT = 14
N_PARAMS = 15

EXPLICIT, IMPLEX, IMPLICIT = 0, 1, 2
