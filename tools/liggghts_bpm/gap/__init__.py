"""Gap diagnosis: which missing physics explains the model-vs-experiment gap of E(Cu content).

Simulator: backend, common, simulate, effects, outside (twin-only effects), twin. Inference: data, evidence,
inference, report, pipeline, benchmark; the command line: cli.
"""
