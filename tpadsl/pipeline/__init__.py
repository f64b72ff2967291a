"""The dataset pipeline of ``tpadsl run`` (docs/pipeline.md): compile → sample → prepare assets →
simulate → verify → caption → render → write, resumable, one run per dataset directory.

* :mod:`.config` — run settings (defaults < YAML < options < ``--set``) and a dataset's identity;
* :mod:`.store` — the dataset directory: lock, temporary build directories, atomic publication;
* :mod:`.stages` — one scene through every stage (:class:`SceneBuilder`);
* :mod:`.executor` / :mod:`.ray_executor` — local processes or Ray tasks;
* :mod:`.progress` — progress per stage and the summary table;
* :mod:`.run` — :func:`run_dataset`; :mod:`.coverage`, :mod:`.export`, :mod:`.gallery` — reports.
"""

from .config import ConfigError, build_config
from .run import run_dataset

__all__ = ["ConfigError", "build_config", "run_dataset"]
