"""Index layout of the flat float64 arrays the compiled kernels exchange (one step).

``meas`` (``N_MEAS``): what :class:`~aftc_flight.controllers.interface.Measured` holds, SI/rad.
``cmd`` (``N_CMD``): :class:`~aftc_flight.controllers.interface.FlightCommand`; ``CMD_HAS_DDOT`` is 1.0
when ``x_out_cmd_ddot_radps2`` is given (else the ddot entries are ignored).
``out`` (``N_OUT``): :class:`~aftc_flight.controllers.interface.ControlOutput` plus the diagnostics the
runner records (rad, rad/s; 0/1 flags as 0.0/1.0).
Channel order everywhere: aileron, elevator, rudder (the seed's δa, δe, δr); wind-axis order
β, α, μ; surface order :data:`aftc_flight.airframe.data.SURFACES`.
"""

N_SURF = 6

# -- meas --
M_T = 0
M_P, M_Q, M_R = 1, 2, 3                 # gyro rates, rad/s
M_PDOT, M_QDOT, M_RDOT = 4, 5, 6        # angular accelerations, rad/s^2
M_BETA, M_ALPHA, M_MU = 7, 8, 9         # x_out_rad (seed order)
M_PHI, M_THETA, M_PSI, M_GAMMA = 10, 11, 12, 13
M_VT, M_ALT, M_QBAR, M_THROTTLE = 14, 15, 16, 17
M_SURF = 18                             # surf_pos_rad[0:6] at 18..23
M_AGE = M_SURF + N_SURF                 # omega_age_s[0:3] (p, q, r sample age, s) at 24..26
N_MEAS = M_AGE + 3

# -- cmd --
C_X = 0            # x_out_cmd_rad [β, α, μ] at 0..2
C_XDOT = 3         # x_out_cmd_dot_radps at 3..5
C_XDDOT = 6        # x_out_cmd_ddot_radps2 at 6..8
C_HAS_DDOT = 9
C_VT = 10
N_CMD = 11

# -- out --
O_SURF = 0                     # surf_cmd_rad[0:6]
O_THROTTLE = 6
O_WCMD = 7                     # p, q, r commands of the outer loop, rad/s, at 7..9
O_FAULT_EST = 10               # NNAS estimate M per channel, rad, at 10..12
O_ALARM = 13                   # 0/1 at 13..15
O_FAILED = 16                  # 0/1 at 16..18
O_RESIDUAL = 19                # residual r (4.20) in channel units, rad, at 19..21
N_OUT = 22
