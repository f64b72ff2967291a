"""Coverage placeholder replaced below."""


def write_coverage(path, ir):
    return None
