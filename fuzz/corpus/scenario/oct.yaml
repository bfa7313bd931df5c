seed: 1
oct:
  sweep:
    k_samples: 1024
