"""Why a trained jump policy's episodes end (``tasks.jumping.diagnosis``), on CPU.

    python experiments/jump_warmstart/diagnose_policy.py checkpoint=RUN/jump-mini_cheetah_model.pt \
        out=diagnosis.json [env.num_envs=48] [seed=3] [key=value ...]
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tasks.jumping.diagnosis import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
