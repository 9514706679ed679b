roi: [1, 2
k: 'abc
