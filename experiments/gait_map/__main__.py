import sys

from experiments.gait_map.study import main

sys.exit(main())
