"""Retargeting captured motion (BVH, AMASS) onto humanoid28 by inverse kinematics (mink on the
MuJoCo model): source key points, scaled by leg length, become position targets."""
