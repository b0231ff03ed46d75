"""Benchmark: RDAC against Drake's InverseDynamicsController and a floor.

Runs the same closed loop (the demo set-ups of rsdac_drake.study.demo: the
mismatched two-link arm and the mismatched iiwa 14, boundary-layer ξ) with
each controller, interleaved, several times, and prints Markdown tables as
it goes (each table's header first, then its rows as they are measured):

1. the harness (iiwa 14, continuous plant, 5 × the repetitions): the
   *floor* against the project's own IDC loop (``simulate_closed_loop``)
   with and without its logs (periodic loggers, and the dense logs that do
   not cut steps, every 10 ms and every 2 ms) and its monitor, with the
   Python trajectory source and T_u the C++ ones replaced, and the RDAC
   loops without logs; then what the dense logs cost after each run;
2. closed-loop CPU time (median over repetitions) against the floor and
   against the project's IDC loop in the same run, steps, evaluations and
   µs per evaluation, for the continuous plant and a discrete plant at
   1 kHz;
3. the cost per controller evaluation alone (a fixed context, inputs
   changed every call), for 2 and 7 joints;
4. how the cost grows with simulated duration;
5. the sampled controller per ξ mode;
6. the anatomy of one continuous-law evaluation (iiwa): the controller
   against its parts, Drake's InverseDynamics alone and twice, a trivial
   Python leaf (the callback floor), the C++ part alone;
7. the sampled controller on the 1 kHz discrete plant (iiwa 14): online
   and with the table, the remedy on and off, against the IDC loop, the
   callback floor (C++ inverse dynamics held by one trivial Python update
   per sample) and the loop with the Coulomb block's constant state kept,
   and the pieces of one sample timed alone;
8. stiff loops: ``integration_scheme: auto`` (the default) against
   today's RK3 at 1e-4 and an accurate RK3 at 1e-7 on the stiff
   light-wrist arm of tests/stiff_arm.py, then against RK3 on every
   shipped scenario and the two demos (ratios, RMS ‖e‖ differences);
   ``stiff_campaign``: a campaign over the box of the light-wrist arm of
   tests/light_wrist_arm.py (RDAC, IDC and PD+G, ``--stiff-draws`` draws
   of 3 s, 2 workers) with auto and with RK3 forced, end to end;
9. the speed targets, measured and met or not;

and, asked for by ``--tables tune``, one tuning study timed whole
(``--tune two_link``, ``--tune-trials N``, ``--workers 2``): wall time,
trials, draws, runs per second.

The floor is what the simulation costs with no project code at all: the
true plant with its own joint damping (no other T_u), Drake's
InverseDynamicsController, the same trajectory as a C++ ``TrajectorySource``
(a C² cubic spline through samples every 1 ms), no Python system and no
logger.

    python scripts/benchmark.py [--reps 3] [--duration 4] [--quick]
                                [--tables harness closed_loop ...]
                                [--stiff-draws 16] [--campaign]
                                [--tune NAME] [--tune-trials N] [--workers N]
    cd scripts && python -m benchmarks ...      # the same

One module per table (``harness``, ``closed_loop``, ``evaluation``,
``duration``, ``sampled``, ``anatomy``, ``sampled_discrete``, ``stiff``,
``stiff_campaign``, ``tune``, ``targets``), what they share in ``runner`` (the set-ups, the floor, one
timed run of a controller kind, the Markdown table), the command line in
``__main__``.

Controllers: ``rdac`` (online nominal model), ``rdac_table`` (the off-line
feedforward table, paper feature ii), ``rdac_1khz`` (sampled at 1 kHz),
``idc`` (Drake's InverseDynamicsController, C++, in the project's harness).
Times are this process's CPU seconds of the simulation alone (the
diagram's construction excluded), medians over the repetitions; the
machine's load still moves them, so compare ratios within one run.
"""
