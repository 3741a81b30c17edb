"""The code behind each command: one typed job function per command (``freewalk map`` ->
``apps.mapping``, ``track`` -> ``apps.tracking``, ``simulate`` -> ``apps.simulate``, ``demo``,
``replay``, ``live``, ``record``).  The CLI is a thin wrapper over these."""
