"""The paper's studies, one module per section (``sec3_*``, ``sec5a_*`` …); installed as gekko_tow.studies.

``gekko-tow reproduce`` finds every module here: ``sec<section>_<topic>`` by its section, any
other (``paper_readings``, which sets the paper's plausible readings side by side) by its name.  Each exposes
``TITLE: str`` and ``run(out_dir, *, quick=False, jobs=1) -> gekko_tow.study.StudyResult``,
and runs as a script too (``python studies/sec5a_constant_ground_speed.py --help``).
"""
