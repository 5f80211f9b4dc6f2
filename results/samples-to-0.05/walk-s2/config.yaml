motion: walk
reward: amp
variant: amp
global_window: 10
beta: 0.5
num_steps: 16
max_samples: 10000000
max_minutes: 0.0
eval_every: 50
eval_episodes: 8
eval_seconds: 10.0
eval_seed: 100
stop_at_dtw: 0.05
checkpoint_every: 25
seed: 2
device: cpu
torch_threads: 0
env:
  num_envs: 256
  policy_hz: 30.0
  physics_hz: 120.0
  nthread: 0
  episode_s: 10.0
  rsi_prob: 0.5
  termination_height: 0.3
  early_termination: true
  action_scale: 1.0
  history: 2
  tracking: false
  start_at_zero: false
  max_qvel: 1000.0
  task:
    name: none
    speed_min: 0.8
    speed_max: 1.3
    resample_prob: 0.006666666666666667
    max_turn: 3.14159
ppo:
  gamma: 0.99
  lam: 0.95
  clip: 0.2
  value_clip: 0.2
  value_loss_coef: 1.0
  entropy_coef: 0.0
  bound_loss_coef: 10.0
  action_bound: 1.0
  learning_rate: 0.0003
  schedule: adaptive
  desired_kl: 0.05
  max_grad_norm: 1.0
  num_epochs: 4
  num_minibatches: 4
  normalize_advantages: true
  actor_hidden:
  - 256
  - 128
  critic_hidden:
  - 256
  - 128
  activation: elu
  init_std: 0.2
  learn_std: true
  obs_clip: 5.0
disc:
  hidden:
  - 256
  - 128
  activation: relu
  loss: bce
  grad_penalty: 5.0
  logit_reg: 0.01
  weight_decay: 0.0001
  lr: 0.0001
  reward_scale: 2.0
  normalize_inputs: true
  replay_size: 100000
  batch_size: 512
  steps_per_iter: 2
weighting:
  rule: fixed
  w_task: 0.0
  w_style: 1.0
  eta: 0.05
  alpha_min: 0.1
  alpha_max: 0.9
  ema: 0.9
  alpha0: 0.5
