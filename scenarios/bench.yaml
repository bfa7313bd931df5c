# The bench (backend: hil): the default scenario's procedure on an ABB
# IRB 120 guided over EGM and an OCT digitizer.  Keys not given here are the
# defaults (`octsuture check-scenario scenarios/bench.yaml --print` shows
# them all).  `octsuture fake-egm` plays the controller for a dry run;
# --set hil.world=simulated runs the same software on the simulated world.
name: bench
seed: 1
backend: hil

hil:
  world: none                 # the real bench
  yes: false                  # the operator confirms every step at the terminal
  egm:
    host: 0.0.0.0             # the PC is EGM's UDP server: the controller's
    port: 6510                # UdpUc device names this address and port
    connect_timeout_s: 10
    start_tolerance_rad: 0.01
    rest_speed_rad_s: 1.0e-3  # a motion ends with the arm at rest …
    settle_s: 0.1             # … for this long
    settle_timeout_s: 2
    realtime_priority: 40     # SCHED_FIFO for the link's thread where allowed
    fake: process             # hil.world simulated: fake-egm as the trial's child (external: you start it; thread)
    world_port: 0             # and the world's arm served to it on this TCP port (0: a free one)
  safety:
    joint_margin_rad: 0.035   # 2° inside the URDF's limits
    speed_fraction: 0.5       # half the IRB 120's joint speeds on a first bring-up
    max_accel_rad_s2: 40
    max_tracking_error_rad: 0.05
    tracking_lag_cycles: 10   # the controller's latency, in 4 ms cycles
    watchdog_s: 0.04          # 10 cycles without a valid message: hold, stop
    tip_box_half_m: [0.1, 0.1, 0.1]
  digitizer:
    board: alazar             # AlazarTech ATS-SDK (built where AlazarApi.h is found); replay: a recording
    system_id: 1
    board_id: 1
    trigger_level: 160
    buffer_timeout_s: 2
    posted_buffers: 4
    replay: none
  galvo:
    margin_m: 5.0e-3
