from mpic.cli import main

main()
