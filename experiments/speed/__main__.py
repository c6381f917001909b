import sys

from experiments.speed.study import main

sys.exit(main())
