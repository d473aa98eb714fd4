    <root BTCPP_format="4">
       <BehaviorTree>
          <WhileDoElse>
            <AlwaysSuccess/>
            <TestA/>
            <TestB/>
            <TestC/>
          </WhileDoElse>
       </BehaviorTree>
    </root>
