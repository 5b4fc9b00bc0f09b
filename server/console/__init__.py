"""server.console"""
