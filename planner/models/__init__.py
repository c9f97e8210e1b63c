"""Motion models, each a margin model of :mod:`planner.plugin.model`: push (:mod:`.push`),
tumble (:mod:`.tumble`), pivot (:mod:`.pivot`) and the multi-mode model over all three
(:mod:`.modes`)."""
