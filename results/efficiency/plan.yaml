title: "# Each run cheaper: throughput, samples to a walk, a final policy that holds still (issue 31)"
intro: |
  Every number below is read from the committed run folders and bench files named in
  `results/efficiency/plan.yaml`, by `python scripts/efficiency_report.py`. Periodic
  evaluations: 8 episodes of at most 10 s from seeded random reference times (selection seed
  100), every 25 iterations (102,400 samples); DTW is `motion.pose_error.reference_match`
  against the training clip (evaluator 2), in the heading frame, the measurement issue's
  calibrated yardstick (as in `results/compare`: per-frame yaw removed, so a walk that holds
  a slightly different course than the clip is not scored for its course), and in world axes
  beside it. "Spread" is max - min of the last 10 periodic evaluations' DTW. Evaluator-1 runs
  (before issue 29) have world axes only.
bench:
  - what: "bench train, preset walk (256 worlds x 16 steps)"
    label: "e736905, before this issue (its bench: 1 warm-up, 6 iterations, one replay)"
    file: results/efficiency/bench/train-walk-before.json
  - what: "bench train, preset walk (256 worlds x 16 steps)"
    label: "this issue's code (2 warm-ups, 6 iterations, each replayed after it)"
    file: results/efficiency/bench/train-walk-after.json
    profile: walk
  - what: "bench train, preset walk, 512 worlds x 8 steps (the same 4,096 samples per iteration in half the env calls)"
    label: "this issue's code, measured after the runs"
    file: results/efficiency/bench/train-walk-512x8.json
  - what: "bench train, preset walk-heading-hierarchical"
    label: "this issue's code"
    file: results/efficiency/bench/train-walk-heading-hierarchical-after.json
    profile: walk-heading-hierarchical
  - what: "bench train --profile --iterations 16, preset walk (256 worlds x 16 steps), pair 1 of 2 back to back"
    label: "torch's OpenMP threads spinning between regions (libgomp's default; the CLI before 2026-12-23)"
    file: results/efficiency/bench/train-walk-spin-1.json
    profile: "walk, spinning threads"
  - what: "bench train --profile --iterations 16, preset walk (256 worlds x 16 steps), pair 1 of 2 back to back"
    label: "OMP_WAIT_POLICY=PASSIVE (the CLI's default since 2026-12-23)"
    file: results/efficiency/bench/train-walk-sleep-1.json
    profile: "walk, sleeping threads"
  - what: "bench train --profile --iterations 16, preset walk (256 worlds x 16 steps), pair 2 of 2 back to back"
    label: "torch's OpenMP threads spinning between regions (libgomp's default; the CLI before 2026-12-23)"
    file: results/efficiency/bench/train-walk-spin-2.json
  - what: "bench train --profile --iterations 16, preset walk (256 worlds x 16 steps), pair 2 of 2 back to back"
    label: "OMP_WAIT_POLICY=PASSIVE (the CLI's default since 2026-12-23)"
    file: results/efficiency/bench/train-walk-sleep-2.json
  - what: "bench train --profile --iterations 16, preset walk, networks (256, 128) x 4 PPO epochs (`--hidden`, `--num-epochs`), one after another"
    label: "sleeping threads, 2026-12-23: what less learning compute would buy (the defaults)"
    file: results/efficiency/bench/train-walk-nets-256x128e4.json
  - what: "bench train --profile --iterations 16, preset walk, networks (128, 64) x 4 PPO epochs (`--hidden`, `--num-epochs`), one after another"
    label: "sleeping threads, 2026-12-23: what less learning compute would buy"
    file: results/efficiency/bench/train-walk-nets-128x64e4.json
  - what: "bench train --profile --iterations 16, preset walk, networks (256, 128) x 2 PPO epochs (`--hidden`, `--num-epochs`), one after another"
    label: "sleeping threads, 2026-12-23: what less learning compute would buy"
    file: results/efficiency/bench/train-walk-nets-256x128e2.json
  - what: "bench train --profile --iterations 16, preset walk, networks (128, 64) x 2 PPO epochs (`--hidden`, `--num-epochs`), one after another"
    label: "sleeping threads, 2026-12-23: what less learning compute would buy"
    file: results/efficiency/bench/train-walk-nets-128x64e2.json
physics: results/efficiency/bench/physics.json
settings:
  - name: "old defaults (evaluator 1)"
    what: "`--preset walk` before this issue (rsi 0.5, learned std from 0.2, no averaging), 10M samples, evaluated every 50 iterations by evaluator 1 (results/samples-to-0.05; `checkpoints/walk` is walk-ship's run: 16 x 20 s every 25 iterations): context, not comparable number for number; their last 10 evaluations span 2M samples"
    stopped: true
    target: dtw
    threshold: 0.05
    budget: 5e6
    runs: [checkpoints/walk, results/samples-to-0.05/walk-s1, results/samples-to-0.05/walk-s2]
  - name: "replay 8192 (half fresh)"
    what: "`--preset walk --disc.replay-size 8192` (about half of each discriminator policy batch from the latest rollout); a screen, stopped at 1.7M"
    stopped: true
    target: dtw
    threshold: 0.05
    budget: 5e6
    runs: [results/efficiency/runs/replay8k-s0]
  - name: "rsi 1, std 0.1"
    what: "`--preset walk --env.rsi-prob 1.0 --ppo.init-std 0.1 --policy-ema 0.98`"
    target: dtw
    threshold: 0.05
    budget: 5e6
    runs: [results/efficiency/runs/rsi1-std01-s0, results/efficiency/runs/rsi1-std01-s1,
           results/efficiency/runs/rsi1-std01-s2]
  - name: "rsi 1, std 0.1, KL annealed"
    what: "as rsi 1, std 0.1, with `--anneal-span 0.3 --anneal-to 0.1`: over the last 30 % of the budget PPO's KL target falls to a tenth (each seed is the same run as rsi 1, std 0.1's until 3.5M: a paired comparison)"
    target: dtw
    threshold: 0.05
    budget: 5e6
    runs: [results/efficiency/runs/anneal-s1, results/efficiency/runs/anneal-s0,
           results/efficiency/runs/anneal-s2]
  - name: "rsi 1, std 0.1, KL and discriminator annealed"
    what: "as rsi 1, std 0.1, KL annealed, with `--anneal-disc`: the discriminator's learning rate falls by the same factor"
    target: dtw
    threshold: 0.05
    budget: 5e6
    runs: [results/efficiency/runs/anneal-disc-s1]
  - name: "rsi 1, std 0.1, 2 PPO epochs"
    what: "rsi 1, std 0.1 with `--ppo.num-epochs 2` (half the update's compute): throughput bought with learning per sample?"
    target: dtw
    threshold: 0.05
    budget: 5e6
    runs: [results/efficiency/runs/epochs2-s0]
  - name: "heading, rsi 1, std 0.1"
    what: "`--preset walk-heading` (amp, w_G = w_S = 0.5) with `--env.rsi-prob 1.0 --ppo.init-std 0.1 --policy-ema 0.98`"
    target: falls
    threshold: 0.1
    budget: 5e6
    runs: [results/efficiency/runs/heading-rsi1-std01-s0, results/efficiency/runs/heading-rsi1-std01-s1,
           results/efficiency/runs/heading-rsi1-std01-s2]
  - name: "jog, rsi 1, std 0.1"
    what: "rsi 1, std 0.1 (with the average) on DeepMimic's jog (not tuned on), 10M samples"
    target: dtw
    threshold: 0.08
    budget: 10e6
    runs: [results/efficiency/runs/jog-rsi1-std01-s0]
  - name: "CMU 35_01, rsi 1, std 0.1"
    what: "rsi 1, std 0.1 (with the average) on CMU 35_01.bvh (retargeted on load; not tuned on), 10M samples"
    target: dtw
    threshold: 0.08
    budget: 10e6
    runs: [results/efficiency/runs/cmu35-rsi1-std01-s0]
  - name: "10M walk-heading, today"
    what: "`--preset walk-heading --max-samples 10000000` on e736905 (before this issue), run back to back with the next row on the same machine: its minutes are the wall-clock comparison"
    target: falls
    threshold: 0.1
    budget: 10e6
    runs: [results/efficiency/runs/heading10m-today]
  - name: "10M walk-heading, new"
    what: "the same command on this issue's code, whose defaults are rsi 1, std 0.1 and the average (e43c7f6), right after"
    target: falls
    threshold: 0.1
    budget: 10e6
    runs: [results/efficiency/runs/heading10m-new]
notes: |
  Reading (words only; the numbers are the tables'):
  - New defaults since e43c7f6: every reset on the reference (`env.rsi_prob` 1.0), the action
    std starting at 0.1 (`ppo.init_std`), the weights' moving average deployed
    (`policy_ema` 0.98), evaluations every 25 iterations; `--preset walk` trains 5M samples.
    They are the "rsi 1, std 0.1" rows' settings.
  - Walk: in the heading frame every seed of the new settings reaches 0.05 m with no falls
    within 5M and its last-10 spread is at most 0.015 m. In world axes only some seeds reach
    0.05 m and none holds still to 0.015 m: a walk with no task drifts a few degrees in
    heading from one evaluation to the next, and world axes count the drift as pose error.
  - Heading: the fall rate is at or below 0.1 by 5M on every seed (the old defaults stopped
    falling at 4.5M on seed 0, results/samples-to-0.05).
  - Annealing: paired runs (bit-identical until annealing starts at 3.5M) land on either side
    of the plain runs; annealing the discriminator too did no better on seed 1. Not adopted.
  - The moving average: its heading-frame spread is within a few millimetres of the trained
    weights' (the recipe, not the average, holds the walk still); its world-axes spread was
    below the trained weights' in every run. Adopted as the deployed policy: it costs nothing.
  - Throughput: the training / physics-only ratio stays at 0.40. On these 2 cores the PPO
    update is compute-bound: its matrix products run at about 190 GFLOP/s, close to the 200
    GFLOP/s a bare 1024 x 256 x 256 product reaches here, and take half of a bare update; ELU
    and Adam take most of the rest. A ratio of 0.7 needs every non-physics stage together
    under about 125 ms per iteration against 365 ms now, i.e. less learning compute per sample
    (fewer epochs, smaller networks), which only a learning curve can justify. The 2-epoch run
    (seed 0) reached the target but ended at a worse walk than 4 epochs on the same seed (its
    best no-fall DTW in the table): less learning per sample, not adopted.
  - Wall clock, 10M walk-heading samples back to back on this machine (the first shared the
    cores with about a minute of tests, the second with nothing): before this issue and now
    take about the same minutes, so a sample costs what it did. The runs are cheaper because they need fewer samples: the new defaults stop falling
    at about 3M instead of 4.5M, hold still (last-10 spread in the heading frame, table), and
    `--preset walk` and the comparison's runs train 5M samples instead of 10M: about half
    the wall clock per run, not the issue's third.
  - 512 worlds x 8 steps: end to end about 14 % more samples/s than 256 x 16 (6.9k vs 6.0k
    in two bench runs back to back; the stored 256 x 16 bench above is from a quieter
    machine), ratio about 0.47: fewer, larger env calls, but still below 0.7. Its training
    run (half the rollout horizon per iteration) was not run: the session ended first, and
    the ratio it could buy does not reach the target.
  - Threads (2026-12-23, an AMD EPYC machine, the bench files record it): torch's OpenMP
    threads spin after each parallel region by default, on the cores MuJoCo's pool steps the
    worlds on. With them sleeping (`OMP_WAIT_POLICY` PASSIVE, now set by the CLI unless the
    user set it) a training iteration's physics and its observations took a fifth less time
    in both back-to-back pairs of the table (and in two earlier pairs, whose files these
    replace), and end-to-end samples/s rose by a tenth to a fifth; the ratio rose less,
    because the physics-only replay gains too. No number of a run changes (only waiting
    does: the behaviour hashes are the same either way).
  - The update's bound (same pairs, and the four network rows): if the whole PPO update ran
    at a bare 2048² matmul's rate on this machine (its elementwise work, loss and optimiser
    free), the ratio would still be about half; with no update at all it would be below
    0.6 at the default 256 worlds x 16 steps (the table's last columns; 512 x 8, with half
    the env calls, would reach about two thirds), and the smaller networks and fewer epochs
    measured reach about half. What is left of an iteration besides physics and the update
    (observations and resets, policy inference, the discriminator) alone exceeds the time
    0.7 allows. So 0.7 cannot be reached on these 2 cores at the default worlds, whatever
    the update or the networks: it needs more cores per learner (for the stages beside the
    physics) or a target stated for such a machine.
  - No solver setting is both faster and equivalent to today's: the capped Newton solver is
    identical but not faster (its solve converges in one or two iterations anyway), PGS and a
    4-iteration cap are faster but move foot contacts.
  - Not tried: MimicKit's fixed std 0.05 with the last layer initialised x0.01, a
    gradient-penalty sweep; ProtoMotions' style termination is built (`--style-termination`)
    and tested but not run here.
