from vlcli.cli import main

main()
