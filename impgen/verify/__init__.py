"""Checks beside the pipeline: an independent numpy implementation of every generated
quantity (:mod:`.reference`, with its own expression interpreter :mod:`.refexpr`; it imports
nothing else of impgen) and ``impgen precision`` (:mod:`.precision`: how far the
single-precision build is from the double one).
"""
