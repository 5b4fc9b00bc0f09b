"""server.campaign"""
