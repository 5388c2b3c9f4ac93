"""What several processes must agree on: PX4 mode numbers, zenoh keys and payloads.

This leaf package imports nothing else of ours.
"""
