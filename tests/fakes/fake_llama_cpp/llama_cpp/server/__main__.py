from llama_cpp.server.app import main

main()
