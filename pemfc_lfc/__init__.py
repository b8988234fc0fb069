"""pemfc_lfc: the seed's PEM fuel cell (ch. 5) and two-area LFC (ch. 6) plants on the aftc_flight core.

Imports numpy, scipy, ``aftc_flight.core``, ``aftc_flight.runtime`` (and, in the runners and
``table61``, the validated scenario model; numba in the compiled kernels, imported on first use);
never JSBSim, Rerun or pymavlink. Design notes,
departures from the seed and measured figures: ``pemfc_lfc/NOTES.md``.

Runners (``aftc_flight.plants`` entries ``pemfc`` and ``lfc``)
-------------------------------------------------------------
- ``pemfc_runner.run(scenario, controller, *, seed, sinks=(), should_stop=..., progress=None,
  engine="compiled") -> RunResult`` controllers ``fbl``, ``active-ftc``; ``pemfc_runner.signal_names()``;
  on an internal ``PEMFCRunConfig`` (``config_from_scenario(scenario, seed)``): ``simulate(cfg, ...)``
  (the Python reference loop), ``simulate_compiled(cfg, ...)`` (the numba kernel),
  ``compiled_unsupported(cfg, sinks) -> reason | None``.
- ``lfc_runner.run(scenario, controller, *, seed, sinks=(), should_stop=..., progress=None,
  engine="compiled") -> RunResult`` controllers ``lqr``, ``resilient``; ``lfc_runner.signal_names()``;
  ``simulate``, ``simulate_compiled``, ``compiled_unsupported`` on ``LFCRunConfig`` (``config_from_scenario``).
- Engines: ``engine="compiled"`` (default) runs the whole loop in the kernel when it covers the run,
  else the Python loop with the reason in ``RunMeta.extra["engine_fallback"]``; ``RunResult.engine``
  and ``RunMeta.extra["engine"]`` say which ran. Both give the same numbers (bit-identical on every
  shipped scenario, tests/pemfc_lfc/test_compiled_engines.py). Sinks, ``should_stop`` and ``progress``
  are served between 0.1 s chunks (``should_stop`` asked per chunk, not per step); sinks polling
  run-time injections (MAVLink) make the run fall back to Python.
- Kernels (numba ``njit(cache=True)``, float64 arrays): ``lfc_kernel.lfc_run_steps``,
  ``pemfc_kernel.pemfc_run_steps`` (+ ``rk4_step``), ``fdi_kernel.nnas_update`` (3.3-3.26, EKF 3.10-3.12,
  m = n = 1), ``fdi_kernel.detector_step``, ``fdi_kernel.analyzer_step`` (Algorithm 1).
- ``table61.table_6_1(scenario_dir=None) -> rows``, ``table61.format_table_6_1(rows)``,
  ``python -m pemfc_lfc.table61``: the seed's Table 6.1 layout, ours next to the seed's values.

PEMFC (``pemfc_model``, ``pemfc_control``)
-------------------------------------------
- ``PEMFCParams``: parameters with their sources/estimates; ``saturation_pressure_atm(T)`` (Springer).
- ``pemfc_rhs(x, u, i_fc, params)``: (5.1)-(5.5); ``affine_terms(x, params) -> f, g1, g2, p`` (5.7)-(5.8);
  ``decoupling_matrix`` G(x) (5.19); ``rk4_step``; ``FastConstants``, ``fast_rhs``, ``fast_rk4``,
  ``fast_output_terms``, ``make_fast_rk4(c)`` (fast_rk4 with the constants bound): the same equations on
  plain floats (used by the runner, tested equal).
- ``PIGains`` / ``PEMFC_PI``: the one PI stabilizer (critically damped double pole at -5 rad/s).
- ``fbl_law`` (5.21), ``actuator_estimate`` (5.20), ``ftc_law`` (5.22), ``output_terms``; ``lowpass_step``
  (optional first-order low-pass of the FD residual, ``PEMFCFDIDefaults.residual_tau_s``; the runner sets
  ``pemfc_runner.NOISY_RESIDUAL_TAU_S`` = 0.5 s when the scenario declares pressure-sensor noise, else 0 = the seed).
- ``PEMFCFDIDefaults``: NNAS (seed 5.5 values), detector, Algorithm 1 tolerance 0.1 pu / 0.2 s.
- ``PEMFCController``: FBL + PI, or + NNAS FD + compensation + core ``FaultAnalyzer`` (redundant valve).

LFC (``lfc_model``, ``lfc_control``)
------------------------------------
- ``AreaParams``, ``AREA1``, ``AREA2``, ``LFCParams``: the PLANT_DATA two-area system.
- ``lfc_matrices(params) -> A, B, C, D`` (6.1)-(6.7); ``discretize(A, B, dt)`` exact ZOH.
- ``uncontrollable_zero_modes``, ``controllable_basis``, ``reduced_model``: the stabilizable realization.
- ``lqr_gain(A, B, Q, R)`` (6.21)-(6.23) on it; ``observer_gain(A, C, poles)`` (6.20, core ``place_gain``).
- ``LFCDesign``: the once-per-plant design (Q = I, R = I, observer poles -6 .. -10.5); ``.gains()``,
  ``.observer()``.
- ``LFCDetectorDefaults`` (0.3 pu, 0.05 s), ``LFCNNASDefaults`` (seed ch. 5 values but θ0 = [2, 0.5, 0.5], Q = TRACKING_Q,
  r_floor = R0).
- ``AnomalyDetector``: core ``LuenbergerObserver`` (6.10) + core ``NNASBank`` O_s (6.11)-(6.18) +
  core ``Detector``, on the identifiable channels (``identifiable_channels``: all but the ACE integrals).
- ``control_law(controller, K, y, o_s)``: ``lqr`` u = -K y (6.22), ``resilient`` u = -K (y - O_s) (6.24).
"""
