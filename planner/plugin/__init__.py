"""The OMPL plugin: the margin-model protocol (:mod:`.model`), the objectives (:mod:`.objective`),
the checkers (:mod:`.checkers`), the planners used and refused (:mod:`.planners`), spaces and
problem definitions (:mod:`.problem`), the motion cost (:mod:`.cost`) and the bottleneck search
(:mod:`.search`). Usable with any margin model in a hand-written OMPL set-up."""
