"""Where each per-vehicle constant sits for the compiled batch step (sim.batch_kernel lays them
out, sim.batch_rk4_numba reads them): columns of the (N, CONSTANT_ROWS) float64 array, and
the flags' order. Units are the right-hand side's (sim.rigid_body_rhs): kg, kg m^2, N s/m, N."""

COL_K, COL_ROT, COL_MUNK, COL_LIN, COL_QUAD = 0, 3, 6, 9, 15
COL_MASS, COL_R_G, COL_WEIGHT, COL_BUOYANCY, COL_INV_HEIGHT, COL_G_ARM, COL_B_ARM, COL_MINV = 21, 22, 25, 26, 27, 28, 31, 34
CONSTANT_ROWS = COL_MINV + 36  # M^-1 row-major, 36 rows
# flags: r_g, arm x, y, z, free surface, current, diagonal M^-1
FLAGS = 7
# the (FLAGS,) int64 flags: 1 where the batch has the term
FLAG_R_G, FLAG_ARM_X, FLAG_ARM_Y, FLAG_ARM_Z, FLAG_SURFACE, FLAG_CURRENT, FLAG_DIAGONAL_MINV = range(FLAGS)
