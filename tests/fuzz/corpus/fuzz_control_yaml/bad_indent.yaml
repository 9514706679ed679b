k: 1
  k_p: 2
