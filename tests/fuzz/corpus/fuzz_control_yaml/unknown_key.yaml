kp: 5
