"""The built-in learners, registered by name (:mod:`actorrl.learn.registry`)."""

from __future__ import annotations

from actorrl.learn import bernstein, klucrl, psrl, union
from actorrl.learn.pooled import Pooled
from actorrl.learn.registry import Learner, register
from actorrl.learn.sparse import sparse_pays, sparse_synchronize_support
from actorrl.learn.synchronize import synchronize


def _paper(pooled: Pooled):
    if sparse_pays(pooled):
        return sparse_synchronize_support(*pooled.support, pooled.reward_sums, pooled.agents,
                                          pooled.total, pooled.max_iter)
    return synchronize(pooled.transitions, pooled.reward_sums, pooled.agents, pooled.total,
                       pooled.max_iter)


def _union(pooled: Pooled):
    if sparse_pays(pooled):
        return union.sparse_synchronize(*pooled.support, pooled.reward_sums, pooled.agents,
                                        pooled.total, pooled.max_iter)
    return union.synchronize(pooled.transitions, pooled.reward_sums, pooled.agents,
                             pooled.total, pooled.max_iter)


def _bernstein(pooled: Pooled):
    if sparse_pays(pooled):
        return bernstein.sparse_synchronize(*pooled.support, pooled.reward_sums,
                                            pooled.agents, pooled.total, pooled.max_iter,
                                            pooled.params["delta"])
    return bernstein.synchronize(pooled.transitions, pooled.reward_sums, pooled.agents,
                                 pooled.total, pooled.max_iter, pooled.params["delta"])


def _kl(pooled: Pooled):
    if sparse_pays(pooled):
        return klucrl.sparse_synchronize(*pooled.support, pooled.reward_sums, pooled.agents,
                                         pooled.total, pooled.max_iter,
                                         pooled.params["delta"])
    return klucrl.synchronize(pooled.transitions, pooled.reward_sums, pooled.agents,
                              pooled.total, pooled.max_iter, pooled.params["delta"])


def _psrl(pooled: Pooled):
    return psrl.synchronize(pooled.transitions, pooled.reward_sums, pooled.total, pooled.seed,
                            pooled.epoch, pooled.max_iter, pooled.params["prior"])


PAPER = register(Learner(
    "paper", _paper,
    description="dist-UCRL's confidence set (Algorithm 2): the L1 radius "
                "sqrt(14 S log(2 M A t) / N), EVI",
))
UNION = register(Learner(
    "union", _union,
    description="dist-UCRL's confidence set before its loosening: the L1 radius "
                "sqrt(2 log(2^S 20 S A (M t)^7) / N), EVI",
))
BERNSTEIN = register(Learner(
    "bernstein", _bernstein, parameters=bernstein.PARAMETERS, check=bernstein.check,
    description="UCRL2-B (Fruit, Pirotta, Lazaric 2020): empirical-Bernstein bounds per "
                "next state and on rewards, EVI over the box on the simplex",
))
KL = register(Learner(
    "kl", _kl, parameters=klucrl.PARAMETERS, check=klucrl.check,
    description="KL-UCRL (Filippi, Cappé, Garivier 2010): transitions in a KL ball of "
                "radius C_P / N, EVI",
))
PSRL = register(Learner(
    "psrl", _psrl, parameters=psrl.PARAMETERS, check=psrl.check,
    description="posterior sampling (Osband, Russo, Van Roy 2013): one MDP from the "
                "Dirichlet / Beta posterior per synchronisation, keyed by (seed, epoch)",
))
