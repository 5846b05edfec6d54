# benchmarks are added per unit
