"""What a run's rows mean, below every user of them: the steady-state rules and the metrics of a
settled run (:mod:`.steady_state`), and the discs' duty, their stresses and fatigue life
(:mod:`.duty`). Sweeps, orbits and the advisor use them; they import neither."""
