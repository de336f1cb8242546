"""Limits of the simulation's inputs: values beyond them cannot be meant, and are refused with
the limit named (issue 11). No imports, so that the command line can use them cheaply."""

#: vertices on the longest member: fewer cannot bend, more than this cannot be meant
MIN_POINTS, MAX_POINTS = 6, 2000
#: rod vertices in all (the pavilion 12 + 12 at 50 points has 1,200)
MAX_VERTICES = 200_000
#: scale factor f (a 0.85 m desktop grid at f = 100 is 85 m)
MAX_SCALE = 100.0
#: Newton iterations per continuation stage
MAX_ITER = 100_000
#: pseudo-friction mu ("stuck" is 1)
MAX_FRICTION_MU = 10.0
#: simulations in one scaling study, and processes running them
MAX_CASES = 1000
MAX_WORKERS = 4096
