"""Motion models, each a margin model of :mod:`planner.plugin.model`: push (:mod:`.push`, with its
collision checks in :mod:`.collisions` and its weave lift in :mod:`.weave`), live z on terrain
(:mod:`.live`), tumble (:mod:`.tumble`), pivot (:mod:`.pivot`), the multi-mode model over all
three (:mod:`.modes`), and the model of a scenario (:mod:`.build`)."""
