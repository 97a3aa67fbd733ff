"""flatbrake.experiments"""
