"""The ``thrunmap`` command line: click commands that translate between shell and library."""
