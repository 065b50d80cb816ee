configs: []
