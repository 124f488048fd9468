"""`simgrasp report`: analytic against dynamic, as a page of tables, plots and pictures.

May import: every stage up to simgrasp.record.
"""
