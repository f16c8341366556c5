"""The studies: experiments of many runs, each turned into tables and figures on one base.

* :mod:`~forage.studies.base`: the execution options every study takes (:class:`StudyOptions`),
  the :class:`Study` a study subclasses, and :func:`run_study`: the folder claimed, the runs
  executed into a resumable store, the summary, tables and figures written as one set;
* :mod:`~forage.studies.paper`: the paper's reproduction (``forage reproduce``: Table I, Figures
  5-8) and the platform calibration (``forage calibrate``);
* :mod:`~forage.studies.robustness`: the algorithms under six error models (``forage robustness``);
* :mod:`~forage.studies.future`: the paper's future work (``forage study nests``, ``capacity``,
  ``arenas``), each a shipped campaign;
* :mod:`~forage.studies.swarm`: the swarm's size, 3 to 768 robots (``forage study swarm``).

How to add a study: docs/architecture.md, "The studies".
"""
