"""Gap diagnosis (issue 10): which missing physics explains the model-vs-experiment gap of E(Cu content).

Simulator side (G2): backend, simulate, effects, twin. Inference side (G1): data, inference, report, cli, benchmark.
"""
