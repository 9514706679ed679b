k: !!float 0.5
k_p: !!str 5
k_o: !custom 3
