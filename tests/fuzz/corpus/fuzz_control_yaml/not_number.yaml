k: fast
