"""The figures the commands draw (``--plot``, a replay's and a campaign's folders), each a module.

``figure.py`` saves them (matplotlib without a screen, imported only when a figure is made).
"""
