"""Evaluation: rollouts of a trained policy in the sim, scored per Table II stage."""
