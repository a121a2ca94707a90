"""The controller-tuning problem: agent vector → valid controller → tracking error on the plant.

Agent (paper: {λ, μ, c_i, w_i, L}; here also the base gains and input scaling), every
gene a box coordinate the optimisers search (``space(kind)`` lists them with bounds):

  lambda, mu        fractional orders λ ∈ [0.5, 1.5], μ ∈ [0.3, 1.2]      (FOPID only)
  log_kp_s, log_ki_s, log_kd_s   log10 of the shoulder (J1-J3) base gains
  log_kp_w, log_ki_w, log_kd_w   log10 of the wrist (J4-J6) base gains
                    kp ∈ [1, 200] duty/rad, ki ∈ [0.05, 5000], kd ∈ [0.0005, 8]
                    (gains="joint": log_kp_1 … log_kd_6, one set per joint, 12 genes more)
  log_scale_e, log_scale_de      log10 of the fuzzy input scalings, scale_e ∈ [1, 1024] 1/rad,
                    scale_de ∈ [0.1, 4] s/rad                            (fuzzy kinds)
  g_e, rho_e, g_de, rho_de       MF geometry per input (below)           (fuzzy kinds)
  L                 rule count, floor of a gene in [9, 50) → 9..49        (fuzzy kinds)
  log_iband_s, log_iband_w       log10 of the integral-separation band i_band (rad) of the
                    shoulder / wrist joints (gains="joint": log_iband_1 … log_iband_6),
                    i_band ∈ [0.0001, 0.1] rad              (structure "feedforward" only)
  log_dcut_s, log_dcut_w         log10 of the derivative low-pass cut-off d_cutoff_hz
                    (gains="joint": log_dcut_1 … log_dcut_6), f_c ∈ [5, 250] Hz
                                                                (structure "feedforward" only, last)

Derivative cut-off (the table's ``d_cutoff_hz``, α = 1 − exp(−2π f_c Ts) of the D term's
first-order low-pass): tuned because the engineer criterion's chatter spec (below) makes
the D term's noise gain a constraint, and the cut-off trades that noise against the
phase lead the damping needs — the textbook's filtered derivative N, with Kd alone the
tuner could only give up damping.  The box runs from 5 Hz (a 32 ms time constant, a tenth
of the 0.3 s settling target: below it the D term's lead is gone where the steps need it)
to 250 Hz (α = 0.79, half the 500 Hz Nyquist rate: above it the filter hardly filters);
log-scaled around the defaults' 100 Hz.  Structure "paper" keeps the defaults' fixed 100 Hz.

Integral-separation band (the controller table's ``i_band``, docs/control.md "Integral
separation"): the integrator integrates e only while |e| ≤ i_band.  The box is centred
(geometrically) on the prototype's 0.02 rad that met every target of issue #13 with R2B
(docs/abc.md) and is log-scaled because what matters is the band's ratio to the errors it
separates, which span decades: below, 0.1 mrad is 5 encoder counts (20 µrad each), where
the band would sit inside the quantisation and the friction limit cycle and stop meaning
anything — far below the 0.5 mrad final-error spec and the errors a 20 % feedforward error
leaves on the robustness circles (≲ 1 mrad), so a narrow band may switch the integrator
off in tracking, which the training set's robust circles then charge.  The floor was
3 mrad until 2026-12-24, then 1 mrad: the first tables tuned with the chatter spec sat
on 3 mrad on three joints (PID J2 with ki at its ceiling: a strong integrator held to a
narrow band), the next on 1 mrad on three joints; above, 0.1 rad stays below the
steps the specs are read on (lstep 0.12 rad, the test's square wave 0.15 rad and the
step case's 0.25–0.4 rad), so a raw step's rise is always separated — a band wider than
the step would be the unseparated integrator (i_band = 0), which the paper structure
already is.  Structure "paper" keeps i_band = 0 (the paper's controller) and has no band
genes: its gene list, and so every paper run, is unchanged.

MF decoding, valid by construction (the checks of ``beearm.control.fuzzy._validate_sets``:
ordered centres in [-1, 1], strictly increasing support edges, neighbours overlap, no
three sets active at once, coverage ≥ 1/256): centres symmetric about AZ = 0 with the
gaps between consecutive centres outwards a, a·g, a·g² (g ∈ [1, 1.5]: resolution finest
near zero, the usual fuzzy-PID layout) scaled so that PL = 1; each set's half-width is
ρ × its gap towards AZ (AZ: ρ·a), ρ ∈ [0.68, 0.95].  With gaps a ≤ b ≤ c:
  overlap  ρ(a + a) > a,  ρ(a + b) > b,  ρ(b + c) > c   ⇐ ρ > g/(1+g) ≤ 0.6;
  no triple overlap  2ρa ≤ 2a, ρ(a + b) ≤ a + b, ρ(a + c) ≤ b + c   ⇐ ρ ≤ 1;
  increasing edges   ρ(b − a) < b, ρ(c − b) < c                       ⇐ ρ < 1;
the margins (0.68 vs 0.6, 0.95 vs 1) cover the Q2.30 rounding, and the coverage minimum,
(w_i + w_{i+1} − Δ)/w_i ≥ 0.13, is far above 1/256.  Every decoded agent is therefore
accepted by ``beearm.tables.from_params`` (the same checks as the firmware's parser);
``decode`` still runs them, so a violated assumption raises instead of scoring.

Rule base: the L cells nearest the centre AZ/AZ (ranked by max(|i_e|, |i_ė|), then
|i_e| + |i_ė|, then cell index; levels i ∈ −3..3) keep the consequent factors of the
committed default rule surface (``host/beearm/data/default_fopid.toml``); the other cells are
absent and the firmware uses the fallback (base) gains there.

Fitness (paper eq. 13): MSE = mean over ticks k and joints j of (q*_j(k) − q_j(k))², in
rad², with q_j the encoder reading, over the training set below, run on the MuJoCo plant
(``beearm.sim.plant.Plant``, default parameters, 1 kHz) closed through the board's own
control path: the parameters are encoded into the table image the board would be sent
(``beearm.tables.encode``), the firmware's parser accepts it (``bk_table_parse``, via
``beearm.native.ctrl.NativeCtrl.from_image``), and every tick runs the firmware's
``bk_ctrl_step`` between armio's integer conversions over the SIL bank model (encoder
counts → Q16.16 with the generated K/shift; duty → PWM-period counts → the Q1.15 the
plant applies) — fw-host's own objects (``sim/cplant/episode.c``; tests/tuning/test_tuning_sil.py
holds the episode's duties to fw-host's SIL log bit for bit).  Each case starts at rest,
unpowered, at its start pose, with the controller reset, armed from tick 0:

  step         from q = 0 every joint steps by STEP_RAD (per joint) at t = 20 ms; 0.6 s
               (600 ticks).
  circle       a Cartesian circle, r = 30 mm, 1.5 s per turn (cruise 126 mm/s), in the
               vertical XZ plane, one turn starting at phase 0 = FK(CIRCLE_Q0), tool
               orientation held, 0.25 s tangential ramps; joint targets by the seeded IK
               of ``beearm.arm.trajectory.path_to_joints`` (every sample checked against the
               planner's v/a limits, ``beearm.sim.armconfig``), held 0.15 s at the start and
               0.1 s at the end; 2.001 s (2001 ticks).  Built once per process (≈ 0.5 s).
  disturbance  hold q = 0 while a torque pulse of DIST_NM (J2, J3) acts for 0.1 s from
               t = 0.1 s; 0.4 s (400 ticks).

Weighting: eq. 13 is kept literally, one mean over all 3001 ticks × 6 joints, so a case
weighs by its length (step 20 %, circle 67 %, disturbance 13 % of the terms); the steps'
large transient errors still dominate the value (typically ≈ 90 % of it), the circle
decides between controllers that step alike.  The circle is deliberately NOT the demo's
evaluation circle (``beearm.rig.experiments.circle_spec``: XY plane, 40 mm, 4 s, from
HOME_Q = (0, −0.4, 0, −0.9, 0, 0)), which is the test set: a different pose (other side
of the base, different elbow/wrist bend), a vertical plane (gravity load changes along
the path), a smaller and 2.7× faster circle (more dynamic, shorter to simulate).  A
tuned table that does well here and on the demo generalises; one that does well only
here would show up in the demo's metrics.  The start from rest under gravity (no
integrator state) is part of every case, as it is of the demo's arm-and-hold.

Criterion (``criterion=``, ``beearm tune --criterion``): "mse" (eq. 13 above, the paper's,
the default; the committed tuned tables use it), "itae", a settling-aware alternative, or
"engineer" (below: tracking plus the step specs and effort, normalised by their targets).
Eq. 13 is dominated by the large errors of the rise, so it pays for a fast rise and hardly
for the overshoot and slow creep after it (docs/abc.md measures 11–14 % overshoot and
8–17 mrad left after 0.75 s on the Fig. 10 square wave).  ITAE weights each error by the
time at which it is read:

  ITAE_c = Σ_k Σ_j t_k·|e_j(k)|·Ts   (rad·s²),   t_k = (k + 1)·Ts from the START of case c
  W_c    = 6 · Σ_k t_k·Ts = 6·Ts²·n_c(n_c + 1)/2   (s²: the same sum for |e| ≡ 1 rad)
  ITAE   = (1/3) Σ_c ITAE_c / W_c                   (rad)

so each case contributes a time-weighted mean absolute error in rad, independent of its
length, and the three cases weigh equally (eq. 13's length weighting would let the 2 s
circle, whose t reaches 2 s, outweigh the 0.6 s step ~10:1 once errors are time-weighted).
t_k counts from the case's start, not from its excitation, because every case starts
from rest, unpowered, under gravity: the start is itself an excitation (the arm sags
until the loop holds it), the step's target moves only 20 ms later (a shift of 3 % of
its length), and one clock for all cases needs no per-case metadata.  The cost is that
the disturbance response (pulse at 0.1 s) is weighted from 0.1 s rather than 0: its
weights run 0.1..0.4 s instead of 0..0.3 s, a flatter ramp.  t_k = (k + 1)·Ts because
e(k) is read after tick k's plant step.  Summation order (both engines): per tick the
|e_j| are added joint 0 to 5 left to right, that sum times t_k (computed (k + 1)·Ts
first) is added to the running sum; the normalisation is done once in Python.

Criterion "engineer": what a controls engineer signs off — tracking on a representative
path, the step specifications met on loaded joints, the tracking kept when the plant and
the feedforward are off, and no more effort than needed — each figure divided by its
target so that 1 means "on target", from the episode's per-tick records (the firmware's
reading q(k) at the start of tick k, Q16.16, and the duty the bank drove).  It runs the
training set above and three more cases (``engineer_set``; eq. 13 and ITAE do not see them):

  lstep        from LSTEP_Q0 = (0.6, −0.7, −0.25, −0.55, −0.35, −0.45) rad (bent, J2/J4
               loaded by gravity), joint by joint with the others holding, a raw set-point
               step to q0_j + 0.12 rad and back to q0_j, each held 0.5 s, after 0.1 s of
               holding q0; 6.1 s (6100 ticks).  The square wave's shape (target_joint, no
               planned velocity: only the gravity feedforward acts) at another pose, step
               size and hold than the test's (HOME_Q, ±0.15 rad, 0.75 s) and the
               validation's (beearm.rig.compare: ±0.1 rad, 0.5 s at HOME_Q).
  robust-a     the training circle on a plant with payload ×1.3 and friction ×0.7, the
               candidate's feedforward perturbed by ``perturb_feedforward(·, seed 100)``;
  robust-b     the same with payload ×0.7, friction ×1.3, seed 102; 2001 ticks each.
               The perturbation is tests/bench/bench_robustness.py's (every ff_v, ff_c,
               ff_a, ff_tau × (1 ± 0.2), sign per term and joint; all gravity parameters
               × (1 ± 0.2), one sign), with other seeds (the bench's are 0–3); 100 draws
               gravity −20 % and 102 +20 %, each paired with the payload change that
               makes its gravity error worse (the corners where the test is missed).  The
               test changes the plant by ×0.5 / ×1.5 on the demo circle.

  J = tracking + overshoot + settling + final + windup + robust + chatter + effort   (dimensionless)
    tracking  = RMS_k |J_p(q*_k)·(q*_k − q(k + 1))| / 0.1 mm   circle case from the end of its
                0.15 s hold (the path itself), the Cartesian error to first order (position
                Jacobian of the target path, central differences of fk, once per process:
                within 2 % of the FK difference at 3 mrad, against 10 ms per evaluation for FK)
    overshoot = Σ_{step, lstep} 10 · mean_j max(0, OS_j / 2 % − 1)   OS of beearm.tuning.response;
                in lstep the worst of the joint's two steps
    settling  = Σ_{step, lstep} 10 · mean_j max(0, T_s,j / 0.3 s − 1)   2 % band (≥ 1 mrad); a joint
                not settled by the end of its window counts as the window (0.58 s, 0.5 s)
    final     = 10 · mean_j max(0, FE_j / 0.5 mrad − 1)         FE_j = the larger of the step's and the
                disturbance case's final error (|mean q − target| over the last 50 ms)
                + 10 · mean_j max(0, FE_lstep,j / 0.5 mrad − 1)  the worst of the joint's lstep steps
    windup    = Σ_{step, lstep} 10 · mean_j W_j / 0.3 s        W_j: response.windup_s (saturated towards
                the step while past the target), summed over the joint's steps; target 0
    robust    = 10 · mean_{robust-a, robust-b} max(0, RMS_c / 0.3 mm − 1)   RMS as tracking's
                = (10/3) · mean_c max(0, RMS_c / 0.1 mm − 3): tracking's normalisation, hinged at
                the issue's 0.3 mm robustness target
    chatter   = 10 · mean_{circle, robust-a, robust-b} mean_j max(0, ΔU_c,j / 0.01 − 1)
                ΔU_c,j = RMS_k (u_j(k) − u_j(k − 1)) along the path (from the end of the hold, as
                tracking; ``response.increment_rms``), duty per tick
    effort    = mean_{k,j} u_j(k)² / 0.5²                        all cases, u the applied duty (1 = full)

Why this shape and these weights.  The targets are the issue's (circle RMS 0.1 mm,
overshoot ≤ 2 %, 2 % settling ≤ 0.3 s, final error ≤ 0.5 mrad, no windup, ≤ 0.3 mm with
the plant and the feedforward off) and the response figures are the report's
(``beearm.tuning.response`` is shared with ``beearm.rig.metrics``), so what is tuned is what
is read.  The specs are constraints, not goals: a hinge max(0, r − 1) pays nothing once a
spec is met, so the optimiser does not buy 0.5 % less overshoot with tracking; their
weight 10 makes a spec missed by 10 % of its target cost as much as 0.1 mm of circle RMS,
so specs are met first and tracking is then minimised.  The mean over the joints keeps a
spec's scale independent of how many joints miss it; the step specs are summed over the
two step cases (each must be met on its own; summing keeps the terms additive over cases).
Why the loaded steps and the robustness circles (issue #13): the step from q = 0 has the
arm stretched upwards (little gravity load) and steps all joints at once, and nothing in
the first three cases changes the plant or the feedforward, so the tables tuned on them
met the training specs and missed the test's square wave (7–13 % overshoot, 0.7–1.7 mrad
final error at HOME_Q) and its robustness cases (0.3–3.5 mm with the feedforward 20 % off).
The lstep figures predict the test's square wave (hand table R2 of docs/feedforward_study.md
§5: lstep 1.02 % / 0.145 s / 0.23 mrad, test 1.06 % / 0.163 s / 0.29 mrad).  The
training circle is 2× faster than the demo circle, so the same feedforward error costs
more there (R2 with kp 40 ki 20 kd 1.2 on J1-J3, 40 10 0.6 on J4-J6: 0.36 / 0.51 mm
here, ≤ 0.23 mm on the test's perturbations): the robustness hinge is on the safe side of the test.  The robustness
term is a spec like the others (a mean of hinges, weight 10 at the relative excess);
tracking is a ratio, not a hinge: it is the objective.  With the loop as it is, the
final-error and robustness specs pull the shoulder Ki apart (the integrator's charge during
a raw step's rise against the low-frequency stiffness that rejects a feedforward error;
docs/abc.md measures it): no gain table of that sweep meets both, and the criterion then
trades the two misses at the same weight — it reports the conflict, it cannot remove it.  Windup has target 0, so it is not
hinged; it is normalised by the settling target.  Effort is a mean square (additive over
cases, like every other term, for early termination) with weight 1 at a 0.5 duty RMS: a
tie-breaker against bang-bang solutions, not a trade against the specs — and blind to
chatter: a duty switching ±0.05 at the tick rate adds 0.0025 to the mean square.  Chatter
is therefore its own spec (added 2026-12-24, after the tables tuned without it switched
±0.04–0.05 duty at the tick rate on the demo circle (RMS of the change 0.08–0.09), docs/abc.md): the RMS of the duty's
tick-to-tick change on the circles, where the reference is smooth and the intended duty
moves by ≪ 0.001 per tick, so what is read is the encoder's 20 µrad quantisation through
the derivative.  Target 0.01 per tick (a ±0.5 % tick-rate switching: inaudible current
ripple, no gear rattle), a hinge of weight 10 like the other specs; read on the circles
only because a set-point step's first ticks legitimately move the duty by far more.
Not included: the steps' rise (the settling spec bounds it), a separate disturbance-peak
spec (no target was given; its recovery is in the final error), the circle's max error
(the RMS bounds it in practice: max/RMS ≈ 2–2.6 on the test circles).

Early termination (``score_params(..., bound=)``, ``Evaluator(X, bound=)``): every term of
every criterion is ≥ 0 and additive over the cases, so after each case the value so far is
a lower bound of the final value; once it reaches the row's bound the remaining cases are
skipped and that lower bound is returned.  ``beearm.optim`` passes as a row's bound the
value of the ABC source the move would replace (kept only if strictly better), so the run
takes the same decisions, bit for bit (tested for both ABCs and two criteria); scouts, the
first population, GA and ACO_R pass no bound.  The gain is modest: measured as plant ticks
simulated in modified-ABC runs (FOPID, SN 5 / 10, 200 / 1000 evaluations; PID, SN 5), 5–13 %
fewer (1.06–1.15×) for both eq. 13 and "engineer" — a move is a small change of its source,
and its partial value after the step case rarely exceeds the source's *total*; putting the
circle first for "engineer" did not help (1.03× against 1.05×).

Evaluation cost: the default parameter files are parsed once per process, MuJoCo's
contact detection and island discovery are off in the tuning plant and its profiling
timers off during the C episode (work whose result nothing reads: the sums are bit for bit
the same, tested), and beearm.control.fuzzy / fracop remember checked sets and finished
designs — together ≈ 24 % less CPU per evaluation (33 → 25 ms, docs/abc.md).  The
engineer criterion's six cases are 13 101 ticks against the first three's 3001 and two more
table builds (the perturbed feedforward): ≈ 105–110 ms CPU per evaluation against 25 ms,
measured for random per-joint agents of each kind at load ≈ 4 (docs/abc.md); the two
robustness circles run last, so early termination skips them for a move already worse.

Structure (``structure=``, ``beearm tune --structure``): the loop the genes are tuned
in.  "paper" (the default) is the paper's: derivative on the measurement, no
feedforward — the committed defaults' structure.  "feedforward" puts the derivative on
the error and the feedforward identified on the MuJoCo arm (``FEEDFORWARD_FILE``,
``beearm identify``; docs/identification.md) into every candidate's table, so the gains
are tuned for the loop they will run in; the written parameter file carries both.
It also tunes the integral-separation band i_band (genes log_iband_*, above) that the
written file carries per joint; "paper" writes none (i_band = 0, integrate always).  The
tuner never sees the model's own feedforward values, only what a lab would identify.

Engines: ``mse`` runs each case in one C call (``beearm.sim.episode``, ≈ 10–18 µs per tick with the machine's load);
``_episode`` steps the same plant from Python with the conversions written out in Python
integers and is the reference (bit-identical sums, tests/tuning/test_tuning_episode.py).

Evaluation is parallel over processes (``Evaluator``; ``workers=1`` runs in-process) or
over a Dask cluster (``DaskEvaluator``, ``beearm tune --scheduler tcp://host:port``); both
are ``beearm.optim.evaluators`` back-ends and give bit-identical values in population order.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from functools import lru_cache, partial
from pathlib import Path

import numpy as np

from beearm import fixedpoint as fx
from beearm import tables as T
from beearm.arm import kinematics
from beearm.arm import trajectory as tr
from beearm.control.ctrl import config_from_table
from beearm.hw import regmap
from beearm.native import feedforward as native_ff
from beearm.native.ctrl import NativeCtrl
from beearm.optim import evaluators
from beearm.optim.evaluators import PoolEvaluator
from beearm.sim import armconfig, episode
from beearm.sim.plant import Plant
from beearm.tuning import response

KINDS = ("pid", "fuzzy_pid", "fopid")
CRITERIA = ("mse", "itae", "engineer")  # the first is the default (paper eq. 13)
UNITS = {"mse": "rad²", "itae": "rad", "engineer": "1"}
TS = 0.001
STEP_RAD = np.array([0.3, 0.25, 0.25, 0.4, 0.4, 0.4])
DIST_NM = np.array([0.0, 2.0, 1.5, 0.0, 0.0, 0.0])
STEP_T, STEP_AT = 0.6, 0.02
DIST_T, DIST_AT, DIST_LEN = 0.4, 0.1, 0.1
CIRCLE_Q0 = (-0.5, -0.6, 0.2, -0.8, 0.3, 0.4)  # rad: start pose (tool ≈ (275, −115, 548) mm)
CIRCLE_R_MM, CIRCLE_PERIOD, CIRCLE_RAMP = 30.0, 1.5, 0.25  # mm, s per turn, s of tangential ramp
CIRCLE_HOLD, CIRCLE_SETTLE = 0.15, 0.1  # s holding the start before, the end after the turn
# engineer criterion only (issue #13): loaded steps at a bent pose, and the training circle
# with the feedforward 20 % off on a changed plant
LSTEP_Q0 = (0.6, -0.7, -0.25, -0.55, -0.35, -0.45)  # rad: bent, loaded; not HOME_Q, Q_VAL, Q_TEST, CIRCLE_Q0
LSTEP_RAD = 0.12  # rad: joint by joint to q0 + A and back (steps +0.12, −0.12 rad)
LSTEP_PRE, LSTEP_HOLD = 0.1, 0.5  # s holding q0 after arming, s holding each step
FF_ERR = 0.2  # relative feedforward error of the robustness cases
# (name, feedforward perturbation seed, payload ×, friction ×): the seeds' gravity signs are
# −1 (100) and +1 (102), each paired with the payload change it cannot follow (the worst
# corners); the test's perturbations are seeds 0-3 (tests/bench/bench_robustness.py)
ROBUST_CASES = (("robust-a", 100, 1.3, 0.7), ("robust-b", 102, 0.7, 1.3))

# Boxes (log10).  ki's ceiling (was 20), kd's floor (was 0.005) and scale_e's ceiling (was
# 16) were widened 2026-12-16: the eq. 13 tables sat on them (PID ki = 20 on both groups
# and kd = 0.005 on the wrist, FOPID shoulder ki = 20 and scale_e = 16, fuzzy-PID scale_e
# = 16), so the optimum lay outside the old box.  Widened again 2026-12-24 (kp 40 → 200,
# ki 100 → 1000, scale_e 64 → 256): the tables `beearm compare` selected with integral
# separation sat on ki = 100 on six joints, kp = 40 on PID J5 and scale_e = 64 — with the
# band keeping the integrator to small errors a large Ki no longer costs overshoot, so the
# box, not the criterion, stopped them.  And kd 2 → 8, scale_e 256 → 1024 the same day:
# the first tables tuned in that box on the 2 ms friction plant sat on kd = 2 (PID J4,
# fuzzy-PID J2, J3, FOPID J2) and scale_e = 256 (both fuzzy kinds).  Every bound stays far
# inside Q16.16 (32767) also after the fuzzy rules' gain factors (≤ 1.4).  And ki 1000 →
# 5000 later that day, with the chatter spec and the derivative cut-off genes: the PID
# tuned then sat on ki = 1000 on J2 with its band on the 3 mrad floor (lowered to 1 mrad).
KP_MAX, KI_MAX, KD_MIN, KD_MAX, SCALE_E_MAX = 200.0, 5000.0, 0.0005, 8.0, 1024.0
_GAINS = [("log_kp", 0.0, math.log10(KP_MAX)), ("log_ki", math.log10(0.05), math.log10(KI_MAX)),
          ("log_kd", math.log10(KD_MIN), math.log10(KD_MAX))]
# The controller's structure around the tuned genes:
#   paper        the paper's loop as the committed defaults have it: D on the measurement,
#                no feedforward;
#   feedforward  D on the error and the feedforward identified on the MuJoCo arm
#                (FEEDFORWARD_FILE, `beearm identify`; docs/identification.md) in every
#                candidate's table, so the gains are tuned for the loop they will run in.
STRUCTURES = ("paper", "feedforward")
FEEDFORWARD_FILE = T.DATA / "feedforward_mujoco.toml"
GAIN_LAYOUTS = ("group", "joint")  # group: shoulder J1-J3 / wrist J4-J6 share gains; joint: one set per joint


def _groups(gains: str) -> list[str]:
    if gains not in GAIN_LAYOUTS:
        raise ValueError(f"gains must be one of {GAIN_LAYOUTS}, not {gains!r}")
    return ["s", "w"] if gains == "group" else [str(j + 1) for j in range(6)]


def _group_of(j: int, gains: str) -> str:
    return ("s" if j < 3 else "w") if gains == "group" else str(j + 1)


@dataclass(frozen=True)
class Gene:
    name: str
    lo: float
    hi: float


I_BAND_BOX = (0.0001, 0.1)  # rad: the integral-separation band's box (docstring), log-scaled
D_CUTOFF_BOX = (5.0, 250.0)  # Hz: the derivative low-pass cut-off's box (docstring), log-scaled


def space(kind: str, gains: str = "group", structure: str = "paper") -> list[Gene]:
    """The agent's genes for a controller kind (the optimiser's box); ``gains`` "group"
    (shoulder/wrist share base gains, the default) or "joint" (per-joint base gains);
    ``structure`` "feedforward" appends the integral-separation bands (one per group or
    joint), "paper" has none."""
    check_structure(structure)
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, not {kind!r}")
    g: list[Gene] = []
    if kind == "fopid":
        g += [Gene("lambda", 0.5, 1.5), Gene("mu", 0.3, 1.2)]
    for grp in _groups(gains):
        g += [Gene(f"{n}_{grp}", lo, hi) for n, lo, hi in _GAINS]
    if kind != "pid":
        g += [Gene("log_scale_e", 0.0, math.log10(SCALE_E_MAX)), Gene("log_scale_de", -1.0, math.log10(4.0)),
              Gene("g_e", 1.0, 1.5), Gene("rho_e", 0.68, 0.95), Gene("g_de", 1.0, 1.5), Gene("rho_de", 0.68, 0.95),
              Gene("L", 9.0, 49.999)]
    if structure == "feedforward":
        g += [Gene(f"log_iband_{grp}", math.log10(I_BAND_BOX[0]), math.log10(I_BAND_BOX[1])) for grp in _groups(gains)]
        g += [Gene(f"log_dcut_{grp}", math.log10(D_CUTOFF_BOX[0]), math.log10(D_CUTOFF_BOX[1])) for grp in _groups(gains)]
    return g


def bounds(kind: str, gains: str = "group", structure: str = "paper") -> tuple[np.ndarray, np.ndarray]:
    s = space(kind, gains, structure)
    return np.array([x.lo for x in s]), np.array([x.hi for x in s])


def mf_sets(g: float, rho: float) -> tuple[list[float], list[float]]:
    """Seven symmetric triangles NL..PL (centres, half-widths), valid by construction."""
    a = 1.0 / (1.0 + g + g * g)
    gaps = [a, a * g, a * g * g]
    pos = np.cumsum(gaps)
    pos[-1] = 1.0
    centres = [-pos[2], -pos[1], -pos[0], 0.0, pos[0], pos[1], 1.0]
    inner = [gaps[2], gaps[1], gaps[0], gaps[0], gaps[0], gaps[1], gaps[2]]
    return [round(float(c), 9) for c in centres], [round(float(rho * w), 9) for w in inner]


@lru_cache(maxsize=None)
def _default_file(kind: str) -> dict:
    """The committed default parameter file of ``kind``, parsed once per process (callers
    copy before changing it): two TOML parses per evaluation were ≈ 10 % of its CPU."""
    return T.load_params(T.DEFAULT_FILES[kind])


def _default_rules() -> list[list]:
    return _default_file("fopid")["defaults"]["fuzzy"]["rules"]


def rule_order() -> list[tuple[int, int]]:
    """All 49 cells (e level, ė level indices 0..6), nearest AZ/AZ first (documented rank)."""
    cells = [(ie, ide) for ie in range(7) for ide in range(7)]
    return sorted(cells, key=lambda c: (max(abs(c[0] - 3), abs(c[1] - 3)), abs(c[0] - 3) + abs(c[1] - 3), c[0] * 7 + c[1]))


def check_structure(structure: str) -> str:
    if structure not in STRUCTURES:
        raise ValueError(f"structure must be one of {STRUCTURES}, not {structure!r}")
    return structure


def _feedforward_section() -> dict:
    """The [feedforward] section of FEEDFORWARD_FILE, parsed once per process."""
    global _FF
    if _FF is None:
        _FF = T.load_params(FEEDFORWARD_FILE)["feedforward"]
    return _FF


_FF = None


def params(kind: str, x, gains: str = "group", structure: str = "paper") -> dict:
    """Agent → parameter file dict (the tables schema's TOML structure), for the loop
    ``structure`` (STRUCTURES)."""
    s = space(kind, gains, structure)
    x = np.asarray(x, dtype=float)
    if x.shape != (len(s),):
        raise ValueError(f"{kind} agent (gains {gains}, structure {structure}) needs {len(s)} genes, got shape "
                         f"{x.shape}" + (" — the box must be bounds(kind, gains, structure)" if structure != "paper" else ""))
    lo, hi = bounds(kind, gains, structure)
    if not (np.all(np.isfinite(x)) and np.all(x >= lo) and np.all(x <= hi)):
        raise ValueError("agent outside its bounds")
    v = dict(zip((g.name for g in s), x.tolist()))
    base = copy.deepcopy(_default_file(kind))
    d = {k: val for k, val in base["defaults"].items() if k != "fuzzy"}
    if kind == "fopid":
        d["lambda"], d["mu"] = round(v["lambda"], 6), round(v["mu"], 6)
    if kind != "pid":
        ce, we = mf_sets(v["g_e"], v["rho_e"])
        cd, wd = mf_sets(v["g_de"], v["rho_de"])
        L = int(math.floor(v["L"]))
        names = ["NL", "NM", "NS", "AZ", "PS", "PM", "PL"]
        table = {(r[0], r[1]): r for r in _default_rules()}
        rules = [list(table[(names[ie], names[ide])]) for ie, ide in rule_order()[:L]]
        d["fuzzy"] = {"scale_e": round(10 ** v["log_scale_e"], 6), "scale_de": round(10 ** v["log_scale_de"], 6),
                      "centres_e": ce, "widths_e": we, "centres_de": cd, "widths_de": wd, "rules": rules}
    joints = []
    for j in range(6):
        grp = _group_of(j, gains)
        joints.append({"name": f"J{j + 1}", "kp": round(10 ** v[f"log_kp_{grp}"], 6),
                       "ki": round(10 ** v[f"log_ki_{grp}"], 6), "kd": round(10 ** v[f"log_kd_{grp}"], 6)})
    out = {"kind": kind, "ts": TS, "defaults": d, "joint": joints}
    if check_structure(structure) == "feedforward":
        d.pop("d_on_measurement", None)
        d["d_source"] = "error"
        for j, jo in enumerate(joints):
            jo["i_band"] = round(10 ** v[f"log_iband_{_group_of(j, gains)}"], 6)
            jo["d_cutoff_hz"] = round(10 ** v[f"log_dcut_{_group_of(j, gains)}"], 3)
        out["feedforward"] = copy.deepcopy(_feedforward_section())
    return out


def decode(kind: str, x, gains: str = "group", structure: str = "paper"):
    """Agent → validated controller configuration (raises if the construction failed)."""
    return config_from_table(T.from_params(params(kind, x, gains, structure)))


# -- the plant runs -----------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """One training episode: the plant starts at rest at ``q0`` (rad), tick k has joint
    targets ``target[k]`` (rad) and, if given, applied joint torques ``torque[k]`` (N·m)."""

    name: str
    q0: np.ndarray
    target: np.ndarray
    torque: np.ndarray | None = None
    # the profile's q̇, q̈ (rad/s, rad/s²; None = at rest): the tick's d_source VELOCITY
    # input and, with the target, the table's feedforward — as the runtime hands them
    target_vel: np.ndarray | None = None
    target_acc: np.ndarray | None = None
    # the plant the case runs on (payload ×, friction ×) and, if not None, the seed of the
    # feedforward perturbation (``perturb_feedforward``) applied to the candidate's table;
    # ``path``: the trajectory it shares with another case ("" = its own)
    plant: tuple[float, float] = (1.0, 1.0)
    ff_seed: int | None = None
    path: str = ""
    # loaded step case: (tick, joint, size rad) of each step
    steps: tuple = ()

    @property
    def ticks(self) -> int:
        return self.target.shape[0]


def _step_case() -> Case:
    n, at = int(round(STEP_T / TS)), int(round(STEP_AT / TS))
    tgt = np.zeros((n, 6))
    tgt[at:] = STEP_RAD
    return Case("step", np.zeros(6), tgt)


def _disturbance_case() -> Case:
    n = int(round(DIST_T / TS))
    trq = np.zeros((n, 6))
    trq[int(round(DIST_AT / TS)):int(round((DIST_AT + DIST_LEN) / TS))] = DIST_NM
    return Case("disturbance", np.zeros(6), np.zeros((n, 6)), trq)


def _circle_case() -> Case:
    q0 = np.array(CIRCLE_Q0)
    T = kinematics.fk(q0)
    r = CIRCLE_R_MM
    v = tr.TWO_PI * r / CIRCLE_PERIOD  # mm/s at cruise
    path = tr.Circle(T[:3, 3] - np.array([r, 0.0, 0.0]), r, T[:3, :3], axes=([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
                     period=CIRCLE_PERIOD, accel=v / CIRCLE_RAMP, ts=TS)
    lim = armconfig.derive()
    smp = tr.path_to_joints(path, q0, lim["vmax"], lim["amax"])  # seeded IK, every sample checked
    q = smp.q
    hold, settle = int(round(CIRCLE_HOLD / TS)), int(round(CIRCLE_SETTLE / TS))
    tgt = np.concatenate([np.repeat(q[:1], hold, axis=0), q, np.repeat(q[-1:], settle, axis=0)])
    rest = lambda a: np.concatenate([np.zeros((hold, 6)), a, np.zeros((settle, 6))])  # noqa: E731
    return Case("circle", q0, tgt, target_vel=rest(smp.qd), target_acc=rest(smp.qdd))


def _lstep_case() -> Case:
    """From LSTEP_Q0, joint by joint (the others holding), a raw set-point step to q0_j + A
    and back to q0_j, each held LSTEP_HOLD — the square wave's shape (target_joint: no
    planned velocity, so gravity feedforward only) at another pose, size and hold."""
    pre, hold = int(round(LSTEP_PRE / TS)), int(round(LSTEP_HOLD / TS))
    q0 = np.array(LSTEP_Q0)
    tgt = np.repeat(q0[None, :], pre + 12 * hold, axis=0)
    steps = []
    for j in range(6):
        k = pre + 2 * j * hold
        tgt[k:k + hold, j] += LSTEP_RAD
        steps += [(k, j, LSTEP_RAD), (k + hold, j, -LSTEP_RAD)]
    return Case("lstep", q0, tgt, steps=tuple(steps))


def _robust_cases(circle: Case) -> tuple[Case, ...]:
    return tuple(Case(name, circle.q0, circle.target, target_vel=circle.target_vel, target_acc=circle.target_acc,
                      plant=(pay, fri), ff_seed=seed, path="circle") for name, seed, pay, fri in ROBUST_CASES)


_CASES: tuple[Case, ...] | None = None
_ENG_CASES: tuple[Case, ...] | None = None


def training_set() -> tuple[Case, ...]:
    """The cases of eq. 13 and ITAE, in summation order (built once per process)."""
    global _CASES
    if _CASES is None:
        _CASES = (_step_case(), _circle_case(), _disturbance_case())
    return _CASES


def engineer_set() -> tuple[Case, ...]:
    """The engineer criterion's cases, in summation order: the training set, the loaded
    steps and the robustness circles (built once per process)."""
    global _ENG_CASES
    if _ENG_CASES is None:
        base = training_set()
        _ENG_CASES = base + (_lstep_case(),) + _robust_cases(base[1])
    return _ENG_CASES


def cases_of(criterion: str) -> tuple[Case, ...]:
    return engineer_set() if check_criterion(criterion) == "engineer" else training_set()


def perturb_feedforward(p: dict, seed: int, rel: float = FF_ERR) -> dict:
    """A copy of parameter dict ``p`` with its [feedforward] ``rel`` off, the recipe of
    tests/bench/bench_robustness.py: every ff_v, ff_c, ff_a, ff_tau of every joint × (1 ± rel),
    sign drawn per term and joint, then all gravity parameters × (1 ± rel) with one sign
    (numpy default_rng(seed), draws in that order).  ``p`` without feedforward: unchanged."""
    if "feedforward" not in p:
        return p
    rng = np.random.default_rng(seed)
    q = copy.deepcopy(p)
    ff = q["feedforward"]
    for key in ("ff_v", "ff_c", "ff_a", "ff_tau"):
        ff[key] = [v * (1 + rel * rng.choice([-1, 1])) for v in ff[key]]
    g = rng.choice([-1, 1])
    ff["gravity"] = [[v * (1 + rel * g) for v in row] for row in ff["gravity"]]
    return q


_PLANTS: dict = {}


def _plant(payload: float = 1.0, friction: float = 1.0):
    """The tuning plant (default parameters; ``payload``/``friction`` scale the model as
    ``Plant(payload_scale=, friction_scale=)``, one per process and pair).  Its model skips
    MuJoCo's contact detection (no geom can collide: contype = conaffinity = 0,
    beearm.sim.model) and constraint-island discovery (one kinematic tree): work whose result
    is not used, ≈ 3 % of an evaluation; tests/tuning/test_tuning_criteria.py holds the sums
    equal to the bit with and without."""
    key = (float(payload), float(friction))
    if key not in _PLANTS:
        pl = Plant(ts=TS, payload_scale=key[0], friction_scale=key[1])
        off = pl._mj.mjtDisableBit  # the plant's mujoco module
        pl.model.opt.disableflags |= int(off.mjDSBL_CONTACT | off.mjDSBL_ISLAND)
        _PLANTS[key] = pl
    return _PLANTS[key]


def _board_io():
    """The board's sensing/actuation constants, from their single sources: K_j and the
    shift of armio's counts → Q16.16 (``beearm.sim.armconfig``, which generates
    arm_config.h) and the PWM period the runtime configures (the register's reset value,
    ``beearm.hw.regmap``, which generates regmap.h)."""

    k = np.array(armconfig.derive()["count_to_q16"], dtype=object)
    period = regmap.MAP.by_name["PWM0_PERIOD"].reset
    return k, armconfig.K_SHIFT, period


def _episode(ctrl, case: Case, arm_at: int = 0, keep: bool = False) -> tuple:
    """Reference: the episode stepped from Python (NativeCtrl.step for the tick, the
    board's conversions written out in Python integers, Plant.advance); returns (Σ squared
    error in rad², Σ_k t_k·Σ_j|e_j(k)| in rad·s, number of ticks).  Per tick, as
    sim/cplant/episode.c runs them on fw-host's objects:

      measured_j = sat32(round_half_up(counts_j · K_j / 2^24))       (armio, Q16.16 rad)
      duty       = bk_ctrl_step(np.round(target · 2^16), measured, ff)   (Q16.16, ±1.0 full;
                   ff = bk_ff_step of the rounded q, q̇, q̈ when the table has feedforward)
      DUTY_j     = clamp(round_half_up(duty_j · P / 2^16), ±P)        (armio, PWM counts)
      raw_j      = clamp(trunc(DUTY_j · 32767 / P), ±32767)           (SIL bank → Q1.15)
      v_j        = ((raw_j · 2^-15) · enable_j) · V_bus               (the plant server)

    with no tick and 0 V before ``arm_at`` (disarmed), the controller reset at it.  The
    squares (and the absolute values) of a tick are summed joint 0 to 5 left to right,
    then added to the running sum, the latter after multiplying by t_k = (k + 1)·Ts (the C
    episode's order).  ``keep``: also the per-tick readings (Q16.16) and the Q1.15 duties
    the bank drove, (n, 6) each, as ``beearm.sim.episode.record`` returns them."""
    plant = _plant(*case.plant)
    plant.reset(case.q0)
    plant.data.qfrc_applied[:] = 0.0
    ctrl.reset()
    k_q16, shift, period = _board_io()
    cpr = plant.counts_per_rad
    q16 = float(1 << 16)
    ts = float(plant.params.ts)
    se = ita = 0.0
    counts = plant.counts.copy()
    rec_m, rec_r = [], []
    for k in range(case.ticks):
        tgt = case.target[k]
        meas = [fx.sat32(fx.round_shr(int(c) * kj, shift)) for c, kj in zip(counts.tolist(), k_q16)]
        raw = np.zeros(6)
        if k >= arm_at:
            if k == arm_at:
                ctrl.reset()
            tq = np.round(tgt * q16).astype(np.int64)
            # the set-point's q̇, q̈ and the table's feedforward, as the C episode and the runtime
            zero = np.zeros(6, np.int64)
            tqd = zero if case.target_vel is None else np.round(case.target_vel[k] * q16).astype(np.int64)
            tqdd = zero if case.target_acc is None else np.round(case.target_acc[k] * q16).astype(np.int64)
            u_ff = native_ff.table_step(ctrl, tq, tqd, tqdd)[0]
            duty = ctrl.step(tq, np.array(meas, dtype=np.int64), u_ff, tqd)
            for j, u in enumerate(duty.tolist()):
                d = min(max(fx.round_shr(u * period, 16), -period), period)
                r = abs(d) * 32767 // period * (1 if d >= 0 else -1)  # C division: toward zero
                raw[j] = min(max(r, -32767), 32767)
        if case.torque is not None:
            plant.data.qfrc_applied[:6] = case.torque[k]
        mask = 1.0 if k >= arm_at else 0.0
        if keep:
            rec_m.append(meas)
            rec_r.append(raw.astype(np.int64))
        plant.advance(raw * (1.0 / 32768.0) * mask * plant.v_bus)
        counts = plant.counts
        e = tgt - counts.astype(np.float64) / cpr
        sk = ak = 0.0
        for v in e.tolist():
            sk += v * v
            ak += abs(v)
        se += sk
        ita += (k + 1) * ts * ak
    plant.data.qfrc_applied[:] = 0.0
    if keep:
        return se, ita, case.ticks, np.array(rec_m, np.int64).reshape(-1, 6), np.array(rec_r).reshape(-1, 6)
    return se, ita, case.ticks


def _episode_c_record(ctrl, case: Case) -> episode.Record:
    """_episode_c with the per-tick records (beearm.sim.episode.record)."""
    plant = _plant(*case.plant)
    plant.reset(case.q0)
    plant.data.qfrc_applied[:] = 0.0
    ctrl.reset()
    try:
        return episode.record(plant, ctrl, case.target, case.torque, target_vel=case.target_vel,
                              target_acc=case.target_acc)
    finally:
        plant.data.qfrc_applied[:] = 0.0


def _episode_c(ctrl, case: Case) -> tuple[float, float, int]:
    """The same episode in one C call on the firmware's objects (beearm.sim.episode):
    bit-identical to _episode."""
    plant = _plant(*case.plant)
    plant.reset(case.q0)
    plant.data.qfrc_applied[:] = 0.0
    ctrl.reset()
    try:
        se, ita = episode.sums(plant, ctrl, case.target, case.torque, case.target_vel, case.target_acc)
    finally:
        plant.data.qfrc_applied[:] = 0.0
    return se, ita, case.ticks


def describe() -> str:
    """One line naming the training set (written into tuned files' headers): the cases of
    eq. 13 / ITAE, then those the engineer criterion adds."""
    extra = engineer_set()[len(training_set()):]
    return ("training set: " + ", ".join(f"{c.name} {c.ticks} ticks" for c in training_set())
            + "; engineer also " + ", ".join(f"{c.name} {c.ticks} ticks" for c in extra) + f" at Ts = {TS:g} s")


def check_criterion(criterion) -> str:
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, not {criterion!r}")
    return criterion


def mse(kind: str, x, engine: str = "c") -> float:
    """Eq. 13 over the training set for one agent (rad²); inf if the plant blew up.
    ``engine`` "c" (default, one C call per case) or "python" (the reference)."""
    return score_params(params(kind, x), "mse", engine)


def itae(kind: str, x, engine: str = "c") -> float:
    """The normalised ITAE over the training set for one agent (rad, module docstring)."""
    return score_params(params(kind, x), "itae", engine)


def objective(kind: str, x, criterion: str = "mse", engine: str = "c", gains: str = "group",
              structure: str = "paper") -> float:
    return score_params(params(kind, x, gains, structure), criterion, engine)


def mse_params(p: dict, engine: str = "c") -> float:
    """Eq. 13 for a parameter-file dict (e.g. a loaded tuned file): the same number
    ``mse`` gave the agent it was written from (``params`` already rounds what it writes)."""
    return score_params(p, "mse", engine)


def score_params(p: dict, criterion: str = "mse", engine: str = "c", bound: float = math.inf) -> float:
    """The criterion's value for a parameter-file dict; inf if the plant blew up.

    ``bound`` (early termination): the cases run in training-set order and, after each but
    the last, the criterion's value so far — a lower bound of the final value, every term
    being ≥ 0 — is compared with it; once it is ≥ ``bound`` the remaining cases are skipped
    and that lower bound is returned (≥ ``bound``, never below the true value).  An
    optimiser that passes, per row, the value a candidate must beat to change its state
    (``beearm.optim``: the source's value for an ABC move) therefore takes the same
    decisions as with the full value (docs/abc.md, "Early termination")."""
    check_criterion(criterion)
    # what the board gets: the image (encode), accepted by the firmware's own parser
    ctrl = NativeCtrl.from_image(T.encode(T.from_params(p)))
    if criterion == "engineer":
        v = engineer_terms(ctrl, engine, bound, params=p)["value"]
        return v if math.isfinite(v) else math.inf
    cases = training_set()
    run = {"c": _episode_c, "python": _episode}[engine]
    n_all = 6 * sum(c.ticks for c in cases)
    se = 0.0
    it = 0.0
    for i, case in enumerate(cases):
        s, a, m = run(ctrl, case)
        se += s
        # ITAE_c / W_c with ITAE_c = a·Ts and W_c = 6·Ts²·m(m + 1)/2
        it += (a * TS) / (6.0 * TS * TS * (m * (m + 1) / 2))
        v = se / n_all if criterion == "mse" else it / len(cases)
        if not math.isfinite(v):
            return math.inf
        if i + 1 < len(cases) and v >= bound:
            return v
    return v


# -- the engineer's criterion ------------------------------------------------------------

ENG_CIRCLE_RMS_MM = 0.1      # target: Cartesian RMS tracking error on the circle, mm
ENG_ROBUST_RMS_MM = 0.3      # target: the same with the plant changed and the feedforward 20 % off, mm
ENG_OVERSHOOT_PCT = 2.0      # target: overshoot of the step, % of the step
ENG_SETTLING_S = 0.3         # target: 2 % settling time of the step, s
ENG_FINAL_RAD = 0.5e-3       # target: final (steady-state) error, rad
ENG_WINDUP_REF_S = 0.3       # windup (target 0 s) scores its share of the settling target
ENG_SPEC_WEIGHT = 10.0       # weight of a spec's relative excess (per joint, averaged)
ENG_EFFORT_REF = 0.5         # duty whose mean square scores 1 in the effort term
ENG_EFFORT_WEIGHT = 1.0
ENG_DU_RMS = 0.01            # target: RMS of the duty's tick-to-tick change on the circles, duty (1 = full)
ENG_TERMS = ("tracking", "overshoot", "settling", "final", "effort", "windup", "robust", "chatter")


def criterion_constants(criterion: str) -> tuple:
    """The named constants of a criterion's definition, (name, value) sorted: what a study
    fingerprints besides a reference score (beearm.rig.compare.setup_fingerprint)."""
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, not {criterion!r}")
    if criterion != "engineer":
        return ()
    return tuple(sorted((k, v) for k, v in globals().items() if k.startswith("ENG_")))


def _hinge(r) -> np.ndarray:
    return np.maximum(0.0, np.asarray(r, float) - 1.0)


def _run_keep(ctrl, case: Case, engine: str):
    """(se, ita, meas rad (n, 6) — the reading at the start of each tick, duty (n, 6) the
    bank drove, 1 = full)."""
    if engine == "python":
        se, ita, _, meas, raw = _episode(ctrl, case, keep=True)
    else:
        r = _episode_c_record(ctrl, case)
        se, ita, meas, raw = r.se, r.ita, r.measured, r.raw
    return se, ita, np.asarray(meas, np.float64) * (1.0 / 65536.0), np.asarray(raw, np.float64) * (1.0 / 32768.0)


_JAC: dict = {}


def _circle_jacobian(case: Case) -> np.ndarray:
    """Position Jacobians (n, 3, 6) in mm/rad along the case's target path, central
    differences of ``kinematics.fk`` (h = 1e-6 rad), once per process and path."""
    key = case.path or case.name
    if key not in _JAC:
        q = case.target
        h = 1e-6
        J = np.empty((q.shape[0], 3, 6))
        for j in range(6):
            d = np.zeros(6)
            d[j] = h
            J[:, :, j] = (kinematics.fk(q + d)[:, :3, 3] - kinematics.fk(q - d)[:, :3, 3]) / (2 * h)
        _JAC[key] = J
    return _JAC[key]


def _circle_rms_mm(case: Case, q: np.ndarray) -> float:
    k0 = int(round(CIRCLE_HOLD / TS))
    e = case.target[k0:-1] - q[k0 + 1:]  # the reading after tick k's step, as e in eq. 13
    ec = np.einsum("kij,kj->ki", _circle_jacobian(case)[k0:-1], e)
    return float(np.sqrt(np.mean(np.sum(ec * ec, axis=1))))


def duty_increment_rms(case: Case, u: np.ndarray) -> np.ndarray:
    """Per joint the RMS of u(k) − u(k − 1) along a circle case's path (from the end of its
    hold, as the tracking figure), in duty (1 = full) per tick."""
    return response.increment_rms(u[int(round(CIRCLE_HOLD / TS)):])


def _lstep_figures(case: Case, q: np.ndarray, u: np.ndarray) -> dict:
    """Per joint the worst over its steps (as beearm.rig.metrics reports the square wave),
    each step's window running to the next step: overshoot %, settling s (not settled
    within the window: the window), final error rad; windup s summed over its steps."""
    os_, ts_, fe, wu = np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6)
    edges = [k for k, _, _ in case.steps] + [case.ticks]
    for (k0, j, size), k1 in zip(case.steps, edges[1:]):
        tt = np.arange(k1 - k0) * TS
        qj, b = q[k0:k1, j], float(case.target[k0, j])
        os_[j] = max(os_[j], response.overshoot_pct(qj, b, size))
        ts_[j] = max(ts_[j], min(response.settling_s(tt, qj, b, size), float(tt[-1])))
        fe[j] = max(fe[j], response.final_error_rad(tt, qj, b))
        wu[j] += response.windup_s(tt, qj, u[k0:k1, j], b, size)
    return {"overshoot_pct": os_, "settling_s": ts_, "final_err_rad": fe, "windup_s": wu}


def engineer_terms(ctrl, engine: str = "c", bound: float = math.inf, cases=None, params: dict | None = None) -> dict:
    """The engineer criterion's terms (module docstring) and their sum ``value``; with a
    finite ``bound``, stops after the case whose partial sum reaches it (``pruned``).
    ``params``: the parameter dict ``ctrl`` was built from, needed (when it has a
    feedforward) for the cases that run it perturbed."""
    cases = engineer_set() if cases is None else cases
    names = [c.name for c in cases]
    if not {"step", "circle", "disturbance"} <= set(names):
        raise ValueError("the engineer criterion needs the step, circle and disturbance cases")
    n_all = 6 * sum(c.ticks for c in cases)
    n_rob = sum(c.ff_seed is not None or c.plant != (1.0, 1.0) for c in cases)
    n_circ = sum(c.path == "circle" or c.name == "circle" for c in cases)
    t = {k: 0.0 for k in ENG_TERMS}
    fe_step = np.zeros(6)
    fe = np.zeros(6)
    final_l = 0.0
    u2 = 0.0
    out = {"pruned": False, "robust_rms_mm": {}, "duty_increment_rms": {}}
    for i, case in enumerate(cases):
        c = ctrl
        if case.ff_seed is not None and (params is None or "feedforward" in params):
            if params is None:
                raise ValueError(f"case {case.name} perturbs the feedforward: pass params=")
            c = NativeCtrl.from_image(T.encode(T.from_params(perturb_feedforward(params, case.ff_seed))))
        _, _, q, u = _run_keep(c, case, engine)
        u2 += float(np.sum(u * u))
        t["effort"] = ENG_EFFORT_WEIGHT * (u2 / n_all) / (ENG_EFFORT_REF ** 2)
        if case.name == "circle" or case.path == "circle":  # the smooth references: what moves is noise
            du = duty_increment_rms(case, u)
            t["chatter"] += ENG_SPEC_WEIGHT * float(np.mean(_hinge(du / ENG_DU_RMS))) / n_circ
            out["duty_increment_rms"][case.name] = du
        if case.name == "step":
            at = int(round(STEP_AT / TS))
            tt = np.arange(case.ticks - at) * TS
            os_, ts_, wu = np.zeros(6), np.zeros(6), np.zeros(6)
            for j in range(6):
                qj, b, s = q[at:, j], float(case.target[-1, j]), float(STEP_RAD[j])
                os_[j] = response.overshoot_pct(qj, b, s)
                ts_[j] = min(response.settling_s(tt, qj, b, s), float(tt[-1]))  # not settled: the window
                fe_step[j] = response.final_error_rad(tt, qj, b)
                wu[j] = response.windup_s(tt, qj, u[at:, j], b, s)
            fe = np.maximum(fe, fe_step)
            t["overshoot"] += ENG_SPEC_WEIGHT * float(np.mean(_hinge(os_ / ENG_OVERSHOOT_PCT)))
            t["settling"] += ENG_SPEC_WEIGHT * float(np.mean(_hinge(ts_ / ENG_SETTLING_S)))
            t["windup"] += ENG_SPEC_WEIGHT * float(np.mean(wu / ENG_WINDUP_REF_S))
            out.update(overshoot_pct=os_, settling_s=ts_)
        elif case.steps:
            r = _lstep_figures(case, q, u)
            t["overshoot"] += ENG_SPEC_WEIGHT * float(np.mean(_hinge(r["overshoot_pct"] / ENG_OVERSHOOT_PCT)))
            t["settling"] += ENG_SPEC_WEIGHT * float(np.mean(_hinge(r["settling_s"] / ENG_SETTLING_S)))
            t["windup"] += ENG_SPEC_WEIGHT * float(np.mean(r["windup_s"] / ENG_WINDUP_REF_S))
            final_l += ENG_SPEC_WEIGHT * float(np.mean(_hinge(r["final_err_rad"] / ENG_FINAL_RAD)))
            out[case.name] = r
        elif case.name == "circle":
            rms = _circle_rms_mm(case, q)
            t["tracking"] = rms / ENG_CIRCLE_RMS_MM
            out["circle_rms_mm"] = rms
        elif case.path == "circle":  # a robustness circle: hinge at its target
            rms = _circle_rms_mm(case, q)
            t["robust"] += ENG_SPEC_WEIGHT * float(_hinge(rms / ENG_ROBUST_RMS_MM)) / n_rob
            out["robust_rms_mm"][case.name] = rms
        elif case.name == "disturbance":
            tt = np.arange(case.ticks) * TS
            fe = np.maximum(fe, [response.final_error_rad(tt, q[:, j], 0.0) for j in range(6)])
        t["final"] = ENG_SPEC_WEIGHT * float(np.mean(_hinge(fe / ENG_FINAL_RAD))) + final_l
        v = sum(t.values())
        if not math.isfinite(v):
            v = math.inf
            break
        if i + 1 < len(cases) and v >= bound:
            out["pruned"] = True
            break
    out.update(t)
    out["final_err_rad"] = fe
    out["value"] = v
    return out


def _rows(kind: str, X: np.ndarray, criterion: str = "mse", bound=None, gains: str = "group",
          structure: str = "paper") -> list[float]:
    """The criterion of each row of X; ``bound`` (n,) or None: per-row early termination
    bounds (``score_params``)."""
    b = np.full(len(X), math.inf) if bound is None else np.asarray(bound, float)
    return [score_params(params(kind, x, gains, structure), criterion, bound=float(bi)) for x, bi in zip(X, b)]


class Evaluator(PoolEvaluator):
    """Batch objective for ``beearm.optim``: rows split over a local process pool; takes
    per-row early-termination bounds (``bounded``)."""

    bounded = True

    def __init__(self, kind: str, workers: int | None = None, criterion: str = "mse", gains: str = "group",
                 structure: str = "paper"):
        space(kind, gains, structure)
        self.kind, self.criterion, self.gains = kind, check_criterion(criterion), gains
        self.structure = check_structure(structure)
        super().__init__(partial(_rows, kind, criterion=criterion, gains=gains, structure=structure), workers)


class DaskEvaluator(evaluators.DaskEvaluator):
    """Batch objective evaluated on a Dask ``distributed`` cluster (``tcp://host:port``)."""

    bounded = True

    def __init__(self, kind: str, scheduler, connect_timeout: float | None = None, criterion: str = "mse",
                 gains: str = "group", structure: str = "paper"):
        space(kind, gains, structure)
        self.kind, self.criterion, self.gains = kind, check_criterion(criterion), gains
        self.structure = check_structure(structure)
        super().__init__(partial(_rows, kind, criterion=criterion, gains=gains, structure=structure), scheduler,
                         connect_timeout=connect_timeout)


def evaluator(kind: str, workers: int | None = None, scheduler=None, criterion: str = "mse", gains: str = "group",
              structure: str = "paper"):
    """The batch objective for ``kind`` under ``criterion`` ("mse": eq. 13, "itae" or
    "engineer") over the gene layout ``gains``: on the scheduler's cluster if given, else local."""
    check_criterion(criterion)
    if scheduler is not None:
        if workers is not None:
            raise ValueError("workers and scheduler exclude each other (the cluster's workers evaluate)")
        return DaskEvaluator(kind, scheduler, criterion=criterion, gains=gains, structure=structure)
    return Evaluator(kind, workers, criterion, gains, structure)


# -- parameter file output -----------------------------------------------------------------

def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(e) for e in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def to_toml(p: dict, header: str = "") -> str:
    """The parameter dict as a TOML parameter file (the subset the schema uses)."""
    out = [f"# {line}" if line else "#" for line in header.splitlines()]
    for k in ("kind", "ts"):
        out.append(f"{k} = {_toml_value(p[k])}")
    d = p["defaults"]
    out += ["", "[defaults]"] + [f"{k} = {_toml_value(v)}" for k, v in d.items() if k != "fuzzy"]
    if "fuzzy" in d:
        out += ["", "[defaults.fuzzy]"] + [f"{k} = {_toml_value(v)}" for k, v in d["fuzzy"].items()]
    for j in p["joint"]:
        out += ["", "[[joint]]"] + [f"{k} = {_toml_value(v)}" for k, v in j.items()]
    if "feedforward" in p:  # the loop's feedforward (structure "feedforward": FEEDFORWARD_FILE's)
        out += ["", "[feedforward]"] + [f"{k} = {_toml_value(v)}" for k, v in p["feedforward"].items()]
    return "\n".join(out) + "\n"


def write_params(path: str | Path, kind: str, x, header: str = "", gains: str = "group",
                 structure: str = "paper") -> None:
    p = params(kind, x, gains, structure)
    text = to_toml(p, header)
    T.from_params(T.tomllib.loads(text))  # what is written must load
    Path(path).write_text(text)
