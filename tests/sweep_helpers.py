"""What the sweep, store and execution tests share: a small grid and the metrics a sweep's row carries."""

GRID = {"rpm": [100.0, 150.0]}
METRICS = ["x_top_amplitude", "delta_stack_min", "delta_stack_max", "F_bit_min", "F_bit_mean", "F_bit_max",
           "stroke_used", "energy_dissipated_per_cycle", "energy_error", "settled_time"]
