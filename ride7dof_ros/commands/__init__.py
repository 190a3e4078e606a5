"""Sub-commands of the ``ride7dof`` command line, one module each."""
