# a list is not a config
- name: a
