"""Planning a scenario and what comes out: push plans (:mod:`.push`), multi-mode plans
(:mod:`.modes`), their files and pictures (:mod:`.plot`)."""
