"""Shared vocabulary of locoman: scenarios, contact modes, robot model, messages, transport.

Nothing in this package talks to the network's peers or the database; it imports
neither ``coordinator`` nor ``workers``.
"""
