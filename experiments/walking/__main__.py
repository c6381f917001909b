import sys

from experiments.walking.study import main

sys.exit(main())
