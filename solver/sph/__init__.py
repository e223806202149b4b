"""The SPH layer: the discretisation (the one owner of h, c0, the caps and the time-step bases),
the kernel, the equation of state, neighbour lists, ghost walls, the pair-loop equations, the
stage sums and energy bookkeeping, the RK4 integrator and the backends that evaluate a stage."""
