"""The command lines of the tools that run the generated C: ``impgen simulate``
(:mod:`.simulate`) and ``impgen analyze`` (:mod:`.analyze`). :mod:`impgen.__main__` holds
the table of every subcommand.
"""
