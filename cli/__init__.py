"""The shell: the `gesture-study` command line (`cli.main`), one module per command group, and the
demo (`cli.demo`, the main job on the embedded defaults, with its page `cli.demo_page`). Everything
a command does is a function of the packages below it; this package only reads flags, checks them
before the work, calls those functions and prints what they did."""
