"""Offline baselines the online model is compared against."""
