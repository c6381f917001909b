import sys

from experiments.emergence.study import main

sys.exit(main())
