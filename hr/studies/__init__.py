"""The studies: one module per notebook, named as the notebook.

``notebooks/X.ipynb``, ``hr/studies/X.py``, ``papermill_params/X/``, ``results/X/`` and
``tests/test_X*.py`` line up. A study module holds the study's config, how its runs are built
and the figures that are its own (and its computed reading where that is a function, as
``toy_horizon.reading``); the notebook configures, calls it, draws and writes.

- :mod:`hr.studies.toy_horizon`: the combination lock (section 4.1), 1-step vs n-step DQN;
- :mod:`hr.studies.data_scaling`: the data-scaling grid (sections 5-6) and the config every
  sweep notebook shares (:class:`~hr.studies.data_scaling.StudyConfig`);
- :mod:`hr.studies.model_size`: SAC+BC with larger networks (appendix C);
- :mod:`hr.studies.flat_ablations`: the other attempts to fix flat SAC+BC (appendix C);
- :mod:`hr.studies.sharsa_ablations`: SHARSA's design choices (appendix, ``sharsa_abl``);
- :mod:`hr.studies.singletask`: reward-based tasks (table ``singletask``);
- :mod:`hr.studies.cli`: ``python -m hr.sweep``, which advances the sweep notebooks' runs.

Below the studies, :mod:`hr.sweep` is the run engine (it knows no study) and
:mod:`hr.plotting` the shared style and the plot kinds several studies draw. Nothing is
imported here, so that importing one study does not import the others.
"""
