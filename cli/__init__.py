"""The ``thrunmap`` command line: click commands that translate between the shell and the library."""
