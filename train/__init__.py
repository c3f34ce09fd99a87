"""Reinforcement-learning training of trail-following policies (PPO); filled by a later issue."""
