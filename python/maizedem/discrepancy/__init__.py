"""The model-discrepancy workflow (SPEC §8, docs/discrepancy.md): locate where a model and
measured data disagree, name the missing effect from a registry of candidate model switches
(or "none"), and show the gap before and after on held-out experiments; with a blind test.
`python -m maizedem.discrepancy run --data DATASET --set SET`."""
