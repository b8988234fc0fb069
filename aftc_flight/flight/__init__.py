"""Flying the YF-22 in JSBSim with the fault-tolerant controllers (issue 4).

Public API
----------
runner.run(scenario, controller, *, seed, sinks=(), should_stop=..., progress=None, fdm=None)
    The plant runner of :mod:`aftc_flight.plants` → :class:`aftc_flight.runtime.RunResult`.
    ``fdm``: a caller-owned ``jsbsim.FGFDMExec`` already loaded with ``wvu_yf22`` (plug-in use:
    load the model in your script, then ``runner.run(scenario, "active-ftc", seed=0, fdm=fdm)``).
plugin.FTCAutopilot(fdm, controller="active-ftc")
    Attach a controller to a FGFDMExec whose loop you own: ``set_command(mu_deg=..)``, ``step()``
    (measure → control → write surface/throttle commands), then your ``fdm.run()``; ``.events``.
runner.signal_names()      the step-record names published (docs/ARCHITECTURE.md + ``*_pilot_deg``, ``true_*``,
                           ``sensor_fault_<ch>_<unit>``: what the sensor faults add to each measurement)
runner.check_scenario(s)   ``[(loc, message)]`` of what the runner refuses before flying (link-fault shapes
                           that would fly silently wrong: delay < dt/2 or < 0, dropout outside [0, 1])
setup.build_controller     controller instance by name with the plant's documented defaults
plant.JSBSimIO             thin JSBSim I/O: start/trim, surface commands, truth, limits, fault hooks;
                           ``JSBSimIO.create(dt, verbose=False)`` (JSBSim's banner only if verbose)
onboard.DataOnboardModel   onboard model (f_in, B per surface, f_out) from the airframe data file
sensors.SensorModel        noise/bias, sensor faults (scenario + run-time, ``clear_runtime``, ``fault_error``),
                           ideal or filtered-gyro angular accelerations; sensors.Truth
guidance.build_plan        command profiles → prefiltered commands with 1st/2nd derivatives
faults.FaultInjector       scenario/run-time actuator faults → JSBSim FCS properties; run-time sensor
                           faults and clears → the sensor model; ``command(k, u)``: what the surfaces
                           receive through the command links (``u`` itself without a link fault)
faults.sensor_faults       scenario sensor faults → core SensorFault for the sensor model
faults.sensor_links        scenario measurement-link faults → a links.LinkBank for the sensor model
faults.unsupported_faults  scenario faults the runner cannot fly, for check_scenario
faults.has_link_faults     whether a fault list holds a link fault (delay, dropout)
links.LinkBank             link faults on a group of links: ``add``, ``transmit(k, sample)``, ``clear_runtime``
links.delay_source / dropout_source / compose_sources
                           pure: index of the sent sample a receiver holds at each step
metrics.flight_metrics     RMSE (4.31), detection delay, estimate RMSE, false alarms, isolation

Scripts: ``scripts/compare_paper.py`` (seed-style tables), ``benchmarks/bench_closed_loop.py``.
"""
