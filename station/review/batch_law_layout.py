"""Where each sliding-mode constant sits in a row of the compiled batch law's (N, PARAMETERS)
table (station.review.batch_law writes it, station.review.batch_law_numba reads it): per-axis
quantities take 4 columns (surge, sway, heave, yaw), flags and the net weight one. Units are
the station law's: C 1/s, eps m/s^2 and rad/s^2, phi m/s and rad/s, forces N and N m, inertia
kg and kg m^2, k 1/s, slopes 1/m (1/rad) and s/m (s/rad), integral bounds m and rad."""

(P_C, P_NEG_EPS, P_PHI, P_SAT, P_FLOOR, P_LIMIT, P_KI, P_BOUND, P_NEG_BOUND, P_INERTIA, P_LIN, P_QUAD, P_K_MIN,
 P_K_SPAN, P_SLOPE_E, P_SLOPE_DE) = range(0, 64, 4)
P_NET, P_CORIOLIS, P_INTEGRATING, P_FUZZY = 64, 65, 66, 67
PARAMETERS = 68
