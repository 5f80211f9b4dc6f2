"""motionprior: Adversarial Motion Priors for physics-simulated characters on CPU MuJoCo."""

__version__ = "0.1.0"
