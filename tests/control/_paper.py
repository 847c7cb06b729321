"""The paper's stiffness blocks and the admittance settings of DESIGN §5, shared by the control tests."""

import numpy as np

# Translational blocks [N/m]; rotational block 50 Nm/rad; M and ζ as DESIGN §5.
K1_PRINTED_T = np.array([[525.0, 194.0, -194.0], [194.0, 662.0, 137.0], [-194.0, 137.0, 662.0]])
K2_T = np.array([[525.0, 0.0, -275.0], [0.0, 800.0, 0.0], [-275.0, 0.0, 525.0]])
K3_T = np.array([[800.0, 0.0, 0.0], [0.0, 525.0, 275.0], [0.0, 275.0, 525.0]])
K4_T = np.diag([300.0, 300.0, 800.0])
KR = np.diag([50.0, 50.0, 50.0])
M = np.diag([1.0, 1.0, 1.0, 0.01, 0.01, 0.01])
ZETA = 2.5
PERIODS = (0.001, 0.002, 0.005, 0.02)
