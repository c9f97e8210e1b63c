"""The OMPL plugin: the margin-model protocol and the run context (:mod:`.model`), the objectives
(:mod:`.objective`), the checkers (:mod:`.checkers`), the planners used and refused
(:mod:`.planners`), the OMPL problem of a model (:mod:`.problem`), the motion cost (:mod:`.cost`)
and the bottleneck search (:mod:`.search`). Usable with any margin model in a hand-written OMPL
set-up."""
