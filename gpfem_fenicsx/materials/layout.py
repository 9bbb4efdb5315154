"""Layout of the float64 parameter vector shared by the elastoplastic kernels.

One vector per material (built by ``materials.parameter_vector(spec)``), read by name:

======  ======================  ===============================================================
index   name                    meaning
======  ======================  ===============================================================
0       P_MODEL                 model id: VON_MISES, TRESCA, CAM_CLAY (``yield_surfaces``)
1       P_STOL                  relative local error of the Sloan substepping
2       P_FTOL                  |f| / scale accepted after drift correction (Su, or pc^2 for MCC)
3       P_INTEGRATION           EXPLICIT, IMPLEX or IMPLICIT
4       P_DT                    time increment of the step (set by the bridge; IMPLEX)
5, 6    P_LAME, P_SHEAR         Hencky elasticity: lambda, G (Pa)
5-8     P_KAPPA_STAR, P_ALPHA,  Houlsby hyperelasticity (Cam clay): kappa*, alpha, G0 (Pa),
        P_G0, P_P0              p0 (Pa)
9-11    P_SU, P_HARDENING,      von Mises / Tresca: Su (Pa), H (Pa), Tresca's corner rounding
        P_ROUNDING              angle theta_T (degrees)
9-12    P_M, P_LAMBDA_STAR,     Modified Cam clay: M, lambda*, pc0 (Pa), Lode dependence
        P_PC0, P_LODE_FIT       (1: Sheng et al 2000)
14      P_TANGENT               1: compute the tangent, 0: stress only (set by the bridge)
15-17   P_CORNER_SIN3,          Tresca's rounded corners, from theta_T: sin 3 theta_T and the
        P_CORNER_A, P_CORNER_B  A, |B| of K = A - B sin 3 theta (``tresca.rounding_constants``)
======  ======================  ===============================================================
"""

P_MODEL, P_STOL, P_FTOL, P_INTEGRATION, P_DT = 0, 1, 2, 3, 4
#: first elastic and first yield/hardening parameter
P_ELASTIC = 5
P_YIELD = 9
P_LAME, P_SHEAR = P_ELASTIC, P_ELASTIC + 1
P_KAPPA_STAR, P_ALPHA, P_G0, P_P0 = P_ELASTIC, P_ELASTIC + 1, P_ELASTIC + 2, P_ELASTIC + 3
P_SU, P_HARDENING, P_ROUNDING = P_YIELD, P_YIELD + 1, P_YIELD + 2
P_M, P_LAMBDA_STAR, P_PC0, P_LODE_FIT = P_YIELD, P_YIELD + 1, P_YIELD + 2, P_YIELD + 3
P_TANGENT = 14
P_CORNER_SIN3, P_CORNER_A, P_CORNER_B = 15, 16, 17
N_PARAMS = 18

EXPLICIT, IMPLEX, IMPLICIT = 0, 1, 2
