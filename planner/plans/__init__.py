"""Planning a scenario and what comes out: one plan for every scenario (:mod:`.plan`: :func:`plan`
and :class:`Plan`), its plan-file fields (:mod:`.fields`, :mod:`.push`, :mod:`.modes`,
:mod:`.forces`), the plan file's text, reader and checks (:mod:`.plan_file`) and its picture
(:mod:`.plot`)."""
