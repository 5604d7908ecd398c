"""The learning core: sample statistics, confidence bounds, EVI and sync rules."""

from actorrl.learn.bounds import confidence_bounds
from actorrl.learn.evi import extended_value_iteration, optimistic_distribution
from actorrl.learn.stats import SampleCounts
from actorrl.learn.synchronize import synchronize

__all__ = [
    "SampleCounts",
    "confidence_bounds",
    "extended_value_iteration",
    "optimistic_distribution",
    "synchronize",
]
