"""The .tpa language files: tpa.lark (syntax) and tpa_net.tpa (the default TPA-Net grammar)."""
