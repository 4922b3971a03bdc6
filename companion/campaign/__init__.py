"""Encounter campaigns: many drawn encounters flown by several arms, scored by one definition.

``swerve campaign run`` (:mod:`companion.campaign.cli`) draws encounters from a model
(:mod:`mission.encounters`), flies each with each arm in the kinematic closed loop or the SITL,
and appends one JSON row per (encounter, arm) to ``rows.jsonl``; ``swerve campaign report``
turns the rows into rates with confidence intervals (:mod:`companion.campaign.metrics`).
"""
